# Health of the plant simulator, published at a low rate.

std_msgs/Header header               # stamp: simulation time
string model                         # plant model name
string mode                          # "realtime" or "lockstep"
uint64 step                          # simulation steps done
uint64 overruns                      # realtime: steps that started later than their deadline + period
float64 max_lateness                 # realtime: worst start lateness so far [s]
uint64 samples_skipped               # realtime, overrun policy "skip": samples simulated but
                                     #     not published because they were already overdue
uint64 lockstep_timeouts             # lockstep: steps taken without the answering command
uint64 commands_accepted             # valve commands accepted
uint64 commands_rejected             # valve commands rejected, all kinds (the three below)
uint64 commands_rejected_malformed   # ... non-finite entry or stamp, wrong size, unknown unit
uint64 commands_rejected_stale       # ... answering an older sample than the latest accepted,
                                     #     or stamped more than command_timeout_s before now
uint64 commands_rejected_future      # ... answering a sample not yet published, or stamped
                                     #     more than stamp_tolerance_s after now
uint64 commands_clamped              # accepted valve commands with an entry clamped to rated
uint64 watchdog_trips                # times the command watchdog forced the valves to 0
bool command_timed_out               # watchdog active now

# Health of the plant simulator, published at a low rate.

std_msgs/Header header               # stamp: simulation time
string model                         # plant model name
string mode                          # "realtime" or "lockstep"
uint64 step                          # simulation steps done
uint64 overruns                      # realtime: steps that started later than their deadline + period
float64 max_lateness                 # realtime: worst start lateness so far [s]
uint64 lockstep_timeouts             # lockstep: steps taken without the answering command
uint64 commands_accepted             # valve commands accepted
uint64 commands_rejected             # valve commands rejected (non-finite, wrong size or unit)
uint64 watchdog_trips                # times the command watchdog forced the valves to 0
bool command_timed_out               # watchdog active now

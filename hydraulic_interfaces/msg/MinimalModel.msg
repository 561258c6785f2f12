# Identified minimal model of a cylinder-driven joint:
#   x_hat = (K / s) exp(-Td s) Phi(u),  Phi = valve dead zone of total width W on u in [-1, 1].

std_msgs/Header header            # stamp: when the identification finished
string joint                      # joint / cylinder name
float64 gain                      # K: stroke velocity per unit of normalised input [m/s]
float64 dead_time                 # Td: aggregated dead time [s]
float64 dead_zone_width           # W: total dead-zone width on the normalised input [1]
float64 gain_stderr               # standard error of K [m/s]
float64 dead_time_stderr          # standard error of Td [s]
float64 dead_zone_width_stderr    # standard error of W [1]
float64 residual_rms              # RMS of measured - model stroke [m]
uint32 sample_count               # encoder samples used in the fit
uint32 iterations                 # optimiser iterations
bool success                      # the optimiser converged
string message                    # the optimiser's message
string source                     # where the data came from (bag path and topics)

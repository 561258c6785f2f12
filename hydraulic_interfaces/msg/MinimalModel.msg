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

# Fit quality: does the model explain the data? (success only says the optimiser converged)
float64 noise_floor               # encoder white noise estimated from the samples alone [m]
float64 residual_to_noise_ratio   # residual_rms / noise_floor [1]
float64 whiteness_block           # length of the blocks whose residual means are tested [s]
uint32 whiteness_lags             # lags of the Ljung-Box statistic (0: too few blocks, untested)
float64 whiteness_statistic       # Ljung-Box Q of the block means [1]
float64 whiteness_p_value         # P(chi^2(whiteness_lags) > Q); NaN when untested
float64[] block_autocorrelation   # normalised autocorrelation of the block means, lags 1..
float64 gain_dead_time_correlation            # correlation of K and Td (from the covariance)
float64 gain_dead_zone_width_correlation      # correlation of K and W
float64 dead_time_dead_zone_width_correlation # correlation of Td and W
bool adequate                     # residual within the noise floor's limit and white
string verdict                    # "adequate" or "inadequate"
string verdict_reason             # the figures behind the verdict

# Model choice (identify_crane_model): the minimal model above, or the extended one below.
# With model_kind "extended" the fields above (gain .. dead_zone_width_stderr, residual_rms,
# iterations, success, message and the fit quality) describe the extended fit, gain and
# dead_zone_width being the means of its two directions; with "minimal" the extended fields
# repeat K and W for both directions.
string model_kind                 # "minimal" or "extended"
string criterion                  # information criterion of the choice: "BIC"
string choice_reason              # why this model was chosen
float64 minimal_criterion         # BIC of the minimal fit [1] (lower is better)
float64 extended_criterion        # BIC of the extended fit [1]; NaN when not fitted
bool minimal_adequate             # verdict of the minimal fit
string minimal_verdict            # "adequate" / "inadequate"
string minimal_verdict_reason
float64 minimal_residual_rms      # [m]
string extended_verdict           # "adequate" / "inadequate" / "not fitted"
string extended_verdict_reason    # or why it was not fitted
float64 extended_residual_rms     # [m]; NaN when not fitted
# Extended model: dx/dt = K+ (u - W+/2) for u > W+/2, K- (u + W-/2) for u < -W-/2, else 0
float64 gain_extending            # K+ (u > 0) [m/s]
float64 gain_retracting           # K- (u < 0) [m/s]
float64 dead_zone_width_extending   # W+: the dead zone's edge at u = W+/2 [1]
float64 dead_zone_width_retracting  # W-: its edge at u = -W-/2 [1]
float64 gain_extending_stderr     # [m/s]
float64 gain_retracting_stderr    # [m/s]
float64 dead_zone_width_extending_stderr   # [1]
float64 dead_zone_width_retracting_stderr  # [1]
# Timing of the samples the fit used: "encoder" (stroke_stamp, exact), "publish" (the publish
# time of the first message carrying each encoder value, as a host sees it) or "receive" (the
# bag's receive times)
string sample_times

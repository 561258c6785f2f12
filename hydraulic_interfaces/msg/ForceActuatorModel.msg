# Identified linear model of a Conrad & Jensen force actuator (valve current -> rod force):
#   (1 + T1 s)(1 + T2 s) q = kq i(t - Td),  C dpm/dt = q - a dv/dt - ct pm,
#   F = a pm - b dv/dt - m d2v/dt2,          C = Vt / (4 beta) (hydraulic capacitance).
# The piston area a and the supply pressure ps are given (not identified). Standard errors
# assume independent residuals; NaN where a value was fixed or is not identifiable.

std_msgs/Header header                  # stamp: when the identification finished
float64 valve_time_constant_1           # T1, the slower valve lag [s]
float64 valve_time_constant_2           # T2, the faster valve lag [s]
float64 valve_time_constant_sum         # T1 + T2 [s] (better determined than each)
float64 pressure_time_constant          # T3 = C / ct [s]
float64 flow_gain                       # kq at the working point [(m^3/s)/A]
float64 flow_gain_coefficient           # kq / sqrt(ps - F0 / a) [(m^3/s)/(A Pa^0.5)]
float64 total_leakage                   # ct, leakage incl. the valve's kqp [(m^3/s)/Pa]
float64 capacitance                     # C = Vt / (4 beta) [m^3/Pa]
float64 dead_time                       # input delay (loop + transport) [s]
float64 viscous_friction                # b [N s/m] (NaN: not identifiable, rod at rest)
float64 valve_time_constant_1_stderr    # [s]
float64 valve_time_constant_2_stderr    # [s]
float64 valve_time_constant_sum_stderr  # [s]
float64 pressure_time_constant_stderr   # [s]
float64 flow_gain_stderr                # [(m^3/s)/A]
float64 total_leakage_stderr            # [(m^3/s)/Pa]
float64 capacitance_stderr              # [m^3/Pa]
float64 dead_time_stderr                # [s]
float64 viscous_friction_stderr         # [N s/m]
float64 working_force                   # F0, mean force of the record [N]
float64 piston_area                     # a, given [m^2]
float64 supply_pressure                 # ps, given [Pa]
float64 residual_rms                    # RMS of measured - model force [N]
uint32 sample_count                     # force samples used in the fit
bool success                            # the optimiser converged
string message                          # the optimiser's message
string source                           # where the data came from (bag path and topics)

# Fit quality (the crane's machinery, hydraulic_identification.core.minimal_model.assess_fit)
float64 noise_floor                     # force white noise from the samples alone [N]
float64 residual_to_noise_ratio         # residual_rms / max(noise_floor, resolution) [1]
float64 whiteness_p_value               # Ljung-Box p of the block-mean residuals; NaN untested
float64 explained_variance              # 1 - var(residual) / var(force) [1]
bool adequate                           # the model explains the data
string verdict                          # "adequate" or "inadequate"
string verdict_reason                   # the figures behind the verdict

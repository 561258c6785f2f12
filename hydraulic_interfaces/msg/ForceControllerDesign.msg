# The gains a force controller computed from its model (Conrad & Jensen design), published
# latched on every redesign, so they can be read back from the running node.
# States of the design model: x1 = q + T2 dq/dt [m^3/s], x2 = q [m^3/s], x3 = p1 - p2 [Pa].

std_msgs/Header header
string strategy                        # active strategy
float64 sample_period                  # [s]
float64 command_delay                  # command acts this long after its sample [s]
bool delay_compensation                # designed on the delay-augmented model
float64[] controller_poles             # continuous-time poles requested [rad/s]
float64 costate_pole                   # [rad/s]
float64[] observer_poles               # [rad/s]
float64[] state_gain                   # L: i = -L x_hat ... [A s/m^3, A s/m^3, A/Pa]
float64 delay_gain                     # gain on the previous command [A/A]
float64 reference_gain                 # H of state feedback [A/N]
float64[] costate_state_gain           # L of the co-state design [A s/m^3, A s/m^3, A/Pa]
float64 costate_delay_gain             # [A/A]
float64 costate_gain                   # L4 [A/(N s)]
float64[] observer_gain                # M of the current estimator [m^3/(s N), m^3/(s N), Pa/N]
float64 feedforward_gain               # a / kq [A/(m/s)]
string feedforward_model               # "linear" (paper) or "orifice"
float64 proportional_gain              # Kp of force feedback [A/N]
float64 integral_gain                  # Ki of force feedback [A/(N s)]
float64[] closed_loop_eigenvalue_magnitudes  # |z| of the active strategy's loop (linear model)

# The design model (Conrad & Jensen's linear model; the paper's constants unless set or pushed)
string model_source                    # "paper" or "parameters" (model_* parameters changed)
float64[] model_valve_time_constants   # T1, T2 [s]
float64 model_pressure_time_constant   # T3 [s]
float64 model_total_leakage            # ct [(m^3/s)/Pa]
float64 model_flow_gain                # kq at the working point [(m^3/s)/A]
float64 model_piston_area              # a [m^2]
float64 model_working_force            # working point of the linearisation [N]

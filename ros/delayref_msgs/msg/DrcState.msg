# The state of a Delayed Reference Control loop at one control tick, as
# delayref records it (`delayref run --mcap`, topic /delayref/state).
# SI units. Contacts are listed in the record's order (signals.csv's).

std_msgs/Header header

# The tick's time t, s (the stamp is t to the nearest nanosecond).
float64 time
# The path variable l = t - t0 - T, s.
float64 path_variable
# The delay T, s.
float64 delay
# The path rate dl/dt = 1 - dT/dt.
float64 path_rate
# The delay rate dT/dt = sum of c(F) over the contacts (or 1 while held).
float64 delay_rate
# The residual of the inner loop's differential IK, m + rad (0 without one).
float64 ik_residual

# The recorded contacts' names, and per contact its normal force, N, and
# its penetration depth, m.
string[] contacts
float64[] normal_force
float64[] depth

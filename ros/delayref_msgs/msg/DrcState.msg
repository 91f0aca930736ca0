# The state of a Delayed Reference Control loop at one control tick, as
# delayref records it (`delayref run --mcap`) and as its ROS 2 node
# publishes it (`delayref ros2`), on topic /delayref/state.
# SI units. Contacts are listed in the record's order (signals.csv's).

# In a recording, the stamp is t to the nearest nanosecond; from the node,
# the stamp of the joint state the tick acted on (ROS time).
std_msgs/Header header

# The tick's time t, s from the start.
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
# its penetration depth, m (empty from the node: a robot does not measure
# it).
string[] contacts
float64[] normal_force
float64[] depth

# The delayed reference x_d = g(l): the tool's pose it asks for, world frame.
geometry_msgs/Pose reference_pose
# Per contact, the rate c(F) its delay law gave, 1/s (0 without a law).
# Empty in a recording, whose signals.csv does not keep it.
float64[] contact_delay_rate

# Whether the path is held, and why in words (empty when it is not): the
# DRC's watchdog, or the node's own holds (not started, an operator's hold,
# a stale, missing, malformed or mismatched input).
bool held
string hold_reason

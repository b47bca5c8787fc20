# mavros_msgs/msg/ExtendedState (MAVLink EXTENDED_SYS_STATE), checked field by field against the
# published definition:
#   mavlink/mavros mavros_msgs/msg/ExtendedState.msg at 1e35a418bb3c485aa58ad28ea5fdea7c696cd3d8
#   (later versions add the landed_state constants TAKEOFF 3 and LANDING 4, not fields).
# landed_state: 0 undefined, 1 on the ground, 2 in the air.

std_msgs/Header header
uint8 vtol_state
uint8 landed_state

# mavros_msgs/msg/AttitudeTarget (the autopilot's attitude target, MAVLink ATTITUDE_TARGET), checked
# field by field against the published definition:
#   mavlink/mavros mavros_msgs/msg/AttitudeTarget.msg at 67bf413ae1b69afc9d0fce186b11849d75bce029.
# type_mask bits: 1, 2, 4 ignore body_rate.x/y/z, 64 ignores thrust, 128 the orientation.

std_msgs/Header header
uint8 type_mask
geometry_msgs/Quaternion orientation
geometry_msgs/Vector3 body_rate
float32 thrust

# mavros_msgs/msg/State (the autopilot's state), checked field by field against the published
# definition:
#   mavlink/mavros mavros_msgs/msg/State.msg at 76095ddcb27829ea9f9531e6e26034ef7904bc1d.
# Older mavros (0a91d06be597e0a98525dd62a3b0eda13f4d100a) has no manual_input: its armed flag
# still decodes in the same place (only the fields after guided move).

std_msgs/Header header
bool connected
bool armed
bool guided
bool manual_input
string mode
uint8 system_status

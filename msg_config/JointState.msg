# sensor_msgs/msg/JointState (mirrored by src/node/messages.rs)
std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort

# std_msgs/msg/Float64MultiArray (mirrored by src/node/messages.rs)
std_msgs/MultiArrayLayout layout
float64[] data

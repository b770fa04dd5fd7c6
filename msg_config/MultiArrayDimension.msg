# std_msgs/msg/MultiArrayDimension (mirrored by src/node/messages.rs)
string label
uint32 size
uint32 stride

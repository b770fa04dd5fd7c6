# lifecycle_msgs/msg/Transition (mirrored by src/node/messages.rs)
uint8 id
string label

# lifecycle_msgs/msg/State (mirrored by src/node/messages.rs)
uint8 id
string label

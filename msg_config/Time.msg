# builtin_interfaces/msg/Time (mirrored by src/node/messages.rs)
int32 sec
uint32 nanosec

# builtin_interfaces/msg/Duration (mirrored by src/node/messages.rs)
int32 sec
uint32 nanosec

# lifecycle_msgs/msg/TransitionDescription (mirrored by src/node/messages.rs)
lifecycle_msgs/Transition transition
lifecycle_msgs/State start_state
lifecycle_msgs/State goal_state

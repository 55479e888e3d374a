# Raw encoder counters of a two-wheeled (differential-drive) robot.

# stamp: when the counters were sampled; frame_id: the robot body frame ("base_link").
std_msgs/Header header
# Raw counters as the encoder hardware reports them: int32 that wrap at +-2^31. Signs are as wired
# (the lab robot's right encoder counts backwards when driving forward); the consumer applies the
# per-wheel inversion flags and ticks-per-revolution (22016 for 512 pulses x 43:1 gear).
int32 left
int32 right

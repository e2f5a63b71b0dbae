# control_msgs/JointTolerance: per-joint bounds of a FollowJointTrajectory goal, in rad, rad/s,
# rad/s^2 for a revolute joint (0 = the server's default, -1 = no bound).
string name
float64 position
float64 velocity
float64 acceleration

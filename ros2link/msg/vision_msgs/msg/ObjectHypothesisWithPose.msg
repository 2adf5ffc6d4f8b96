# vision_msgs 4.x
vision_msgs/ObjectHypothesis hypothesis
geometry_msgs/PoseWithCovariance pose

# vision_msgs 4.x
vision_msgs/Point2D position
float64 theta

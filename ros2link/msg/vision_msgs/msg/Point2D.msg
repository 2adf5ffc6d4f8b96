# vision_msgs (ros-perception/vision_msgs 4.x, as in ROS 2 Jazzy)
float64 x
float64 y

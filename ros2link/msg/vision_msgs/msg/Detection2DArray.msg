# vision_msgs 4.x
std_msgs/Header header
vision_msgs/Detection2D[] detections

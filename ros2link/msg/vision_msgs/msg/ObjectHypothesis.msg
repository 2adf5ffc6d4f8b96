# vision_msgs 4.x
string class_id
float64 score

"""ROS 2 on Zenoh without ROS: rmw_zenoh's key layout, attachment and graph tokens, and the
CDR messages (rosbags) that a swarm peer reads from and writes to a ROS 2 robot (docs/ros2.md).

Imports nothing of ours (rosbags and zenoh only): ``peer`` and ``sim_bridge`` build on it.
"""

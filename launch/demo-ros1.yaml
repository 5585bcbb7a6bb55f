# The demo in ROS 1: build/bin/stylecast launch launch/demo-ros1.yaml
#
# As launch/demo.yaml (simulator, node), with a ROS master on 127.0.0.1:11311 and stylecast-ros1
# publishing each walker's predicted window and observed pose as visualization_msgs/MarkerArray
# on /stylecast/prediction/<subject> and /stylecast/observed/<subject> (frame "stylecast").
# Then, in another shell: export ROS_MASTER_URI=http://127.0.0.1:11311; rostopic echo -n 1
# /stylecast/prediction/walker; or rviz with fixed frame "stylecast" and a MarkerArray display.
# Needs Debian's ROS 1 core (scripts/setup installs it) and a port 11311 that is free.
description: the demo, bridged into ROS 1 (a master, MarkerArrays per subject)
requires_data: [bandai2]
processes:
  - name: master
    exec: rosmaster
    args: [--core, -p, "11311"]
    env: {ROS_IP: 127.0.0.1, ROS_HOME: /tmp/stylecast-ros}
  - name: sim
    exec: ${bin}/stylecast-sim
    args: [--scenario, "${expanded:demo-scenario.yaml}", --pub, "${endpoint:sim}", --status-period, "30"]
  - name: node
    exec: ${bin}/stylecast-node
    args: [--sub, "${endpoint:sim}", --pub, "${endpoint:node}", --model, ../models/bandai-locomotion,
           --status-period, "5"]
  # It refuses to start until the master answers; the launcher does not restart it, so it
  # waits a little first.
  - name: ros1
    exec: /bin/sh
    args: [-c, "sleep 2 && exec \"$0\" --sub \"$1\" \"$2\"", "${bin}/stylecast-ros1", "${endpoint:node}", "${endpoint:sim}"]
    env: {ROS_MASTER_URI: "http://127.0.0.1:11311", ROS_IP: 127.0.0.1, ROS_HOME: /tmp/stylecast-ros}

# The demo on Human3.6M: build/bin/stylecast launch launch/h36m.yaml [--duration S]
#
# stylecast-sim replays S5 walking_1 (the benchmark's test subject) at 25 fps, looped, with a
# style switch every 5 s to a demonstration from another S5 take (h36m-scenario.yaml);
# stylecast-node predicts with models/h36m; the live scorer prints position errors at
# 100/200/333 ms (at 25 fps: 80/200/320 ms, whole frames) against zero velocity, and latency.
description: H3.6M S5 walking, style switches every 5 s, live scores
requires_data: [h36m]
processes:
  - name: sim
    exec: ${bin}/stylecast-sim
    args: [--h36m, "${data}/h36m/S5/walking_1.txt", --subject, S5, --loop,
           --scenario, "${expanded:h36m-scenario.yaml}", --pub, "${endpoint:sim}", --status-period, "30"]
  - name: node
    exec: ${bin}/stylecast-node
    args: [--sub, "${endpoint:sim}", --pub, "${endpoint:node}", --model, ../models/h36m, --status-period, "5"]
  - name: score
    exec: ${bin}/stylecast
    args: [topic, score, --sub, "${endpoint:sim}", --sub, "${endpoint:node}", --window, "5"]

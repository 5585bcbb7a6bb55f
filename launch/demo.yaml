# The one-command demo: build/bin/stylecast launch launch/demo.yaml [--duration S]
#
# stylecast-sim replays Bandai-Namco walking test takes as live pose streams, with a style
# switch every 5 s (demo-scenario.yaml); stylecast-node predicts every subject's next frames
# with models/bandai-locomotion, conditioned on the requested style; the live scorer matches
# each predicted frame with the real one when it arrives and prints, every second and per
# subject, the position error at 100/200/333 ms ahead next to the zero-velocity guess, and
# the windows' latency; stylecast view serves it all to Foxglove on port 8765. Ctrl-C stops
# everything. Format of this file: docs/launch.md.
description: Bandai-Namco locomotion, style switches every 5 s, live scores
requires_data: [bandai2]
processes:
  - name: sim
    exec: ${bin}/stylecast-sim
    args: [--scenario, "${expanded:demo-scenario.yaml}", --pub, "${endpoint:sim}", --status-period, "30"]
  - name: node
    exec: ${bin}/stylecast-node
    args: [--sub, "${endpoint:sim}", --pub, "${endpoint:node}", --model, ../models/bandai-locomotion,
           --status-period, "5"]
  - name: score
    exec: ${bin}/stylecast
    args: [topic, score, --sub, "${endpoint:sim}", --sub, "${endpoint:node}", --window, "5"]
  # Open http://127.0.0.1:8765/ in a browser: the walkers and their predicted windows in 3-D.
  # Foxglove (app or web) connects to ws://127.0.0.1:8765 and shows every topic and the scene
  # (stylecast view, docs/view.md). It prints both as it starts.
  - name: view
    exec: ${bin}/stylecast
    args: [view, --sub, "${endpoint:sim}", --sub, "${endpoint:node}", --port, "8765"]

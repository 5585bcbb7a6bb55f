# The demo, recorded: build/bin/stylecast launch launch/demo-record.yaml --duration S
#
# As launch/demo.yaml (simulator, node, live scores), with `stylecast bag record` taking every
# topic of the simulator and the node into build/demo.mcap. Then: stylecast bag info
# build/demo.mcap; stylecast bag play build/demo.mcap --pub EP.
description: the demo, with every topic recorded into an MCAP bag
requires_data: [bandai2]
processes:
  - name: sim
    exec: ${bin}/stylecast-sim
    args: [--scenario, "${expanded:demo-scenario.yaml}", --pub, "${endpoint:sim}", --status-period, "30"]
  - name: node
    exec: ${bin}/stylecast-node
    args: [--sub, "${endpoint:sim}", --pub, "${endpoint:node}", --model, ../models/bandai-locomotion,
           --status-period, "5"]
  - name: record
    exec: ${bin}/stylecast
    args: [bag, record, --sub, "${endpoint:sim}", --sub, "${endpoint:node}", --out, "${dir}/../build/demo.mcap"]

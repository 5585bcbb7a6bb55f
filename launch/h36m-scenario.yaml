# Style switches for launch/h36m.yaml (an expanded copy is passed to stylecast-sim --scenario;
# the subject S5 comes from its command line). Every 5 s a 2 s demonstration (50 frames at
# 25 fps) from another S5 take: walking_2, walkingdog_1, walkingtogether_1, walking_1 again.
# The cycle runs 4 times (80 s); the last style then stays. Format: docs/scenario.md.
events:
  - {at: 0.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walking_2.txt, from: 100, to: 150, name: walking}}
  - {at: 5.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walkingdog_1.txt, from: 100, to: 150, name: walkingdog}}
  - {at: 10.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walkingtogether_1.txt, from: 100, to: 150, name: walkingtogether}}
  - {at: 15.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walking_1.txt, from: 100, to: 150, name: walking}}
  - {at: 20.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walking_2.txt, from: 100, to: 150, name: walking}}
  - {at: 25.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walkingdog_1.txt, from: 100, to: 150, name: walkingdog}}
  - {at: 30.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walkingtogether_1.txt, from: 100, to: 150, name: walkingtogether}}
  - {at: 35.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walking_1.txt, from: 100, to: 150, name: walking}}
  - {at: 40.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walking_2.txt, from: 100, to: 150, name: walking}}
  - {at: 45.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walkingdog_1.txt, from: 100, to: 150, name: walkingdog}}
  - {at: 50.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walkingtogether_1.txt, from: 100, to: 150, name: walkingtogether}}
  - {at: 55.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walking_1.txt, from: 100, to: 150, name: walking}}
  - {at: 60.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walking_2.txt, from: 100, to: 150, name: walking}}
  - {at: 65.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walkingdog_1.txt, from: 100, to: 150, name: walkingdog}}
  - {at: 70.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walkingtogether_1.txt, from: 100, to: 150, name: walkingtogether}}
  - {at: 75.0, subject: S5, style_demo: {h36m: ${data}/h36m/S5/walking_1.txt, from: 100, to: 150, name: walking}}

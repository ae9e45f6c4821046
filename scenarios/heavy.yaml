# Heavier load: m1 = 0.6 kg instead of 0.3 kg. The override changes the parameters that both the
# MuJoCo plant and the controller's design model are built from (hover thrust 22.8 N instead of 19.8 N).
name: heavy
description: "scenario 3 with a 0.6 kg load (params override m1), 20 s"
duration: 20.0
reference:
  steps:
    - {t: 0.0, x: 0.5, y: 0.5}
params:
  m1: 0.6
seed: 0

# The scenario of datasets/samples/lab-perceived: the lab plant, perceived with one noiseless
# frontal view of the eye-in-hand camera at 0.4 m (at the default 0.55 m the frontal
# view of this plant puts the arm in self-collision), the heuristic planner on a front fruit.
# Re-record with: cropsim trial --scenario datasets/samples/lab-perceived.yaml --no-timings \
#   --record datasets/samples/lab-perceived
seed: 1
stem_estimate: {mode: perceived}
camera: {noise: none}
look: {views: 1, distance_m: 0.4}
target: {side: front}

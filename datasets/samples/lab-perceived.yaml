# The scenario of datasets/samples/lab-perceived: the lab plant, perceived with one noiseless
# frontal view of the eye-in-hand camera, the heuristic planner on a front fruit.
# Re-record with: cropsim trial --scenario datasets/samples/lab-perceived.yaml --no-timings \
#   --record datasets/samples/lab-perceived
seed: 1
stem_estimate: {mode: perceived}
camera: {noise: none}
look: {views: 1}
target: {side: front}

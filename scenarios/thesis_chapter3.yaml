# The thesis's chapter-3 simulation setup (K. Muelling 2013, section 3.3.3, evaluation of the Mixture of
# Motor Primitives in simulation): "the balls were served equally distributed on an area of
# 1.1 m x 0.3 m", "for the simulation of the ball, we neglected air drag", and the target on the
# opponent's court "was fixed to the center of the court" (section 3.3.1). The thesis's player there
# received the true ball state. Everything not written here is the chapter-2 default
# (thesis_chapter2.yaml).
world:
  ball:
    drag_coefficient: 0.0
launcher:
  target_size: [1.1, 0.3]
planner:
  strategy:
    # The centre of the opponent's court: x = 0, y half-way between the net (-1.67) and the
    # opponent's end line (-3.04).
    targets_xy: [[0.0, -2.355]]
seed: 0

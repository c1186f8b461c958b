# Koç, Maeda and Peters, "Online optimal trajectory generation for robot table tennis" (RAS 2018): their
# noise protocol adds Gaussian observation noise of sigma = 0.02 m on each axis to the ball positions.
# Here the 60 Hz cameras see the ball with that noise and the filter is told so. Everything not written
# here is the chapter-2 default (thesis_chapter2.yaml).
perception:
  vision:
    noise_std: [0.02, 0.02, 0.02]
  estimator:
    measurement_std: [0.02, 0.02, 0.02]

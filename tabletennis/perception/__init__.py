"""Perception (thesis sections 2.3.1-2.3.2): 60 Hz vision, the ball's EKF, the hitting-plane predictor.

    vision.py      VisionSystem: noisy, late, sometimes blind 60 Hz measurements of the true ball
    ekf_model.py   the filter's spin-free process model (Eq. 2.1 + table bounce) and its Jacobians
    estimator.py   BallEstimator: filterpy's ExtendedKalmanFilter as a LeafSystem, with track logic
    predictor.py   HittingPlanePredictor: the reference model rolled forward to the hitting plane
    pipeline.py    add_perception(builder, world, config): the three blocks wired to a world
    config.py      VisionConfig, EstimatorConfig, PredictorConfig, PerceptionConfig
"""

"""Robot models: a URDF loaded into Pinocchio (``RobotModel``: model, data, dynamics; its
loader and argument checks), its forms over many states (``robot.batch``: the traced RNEA,
vectorized kinematics), the registry of known robots, payloads, the closed-form two-link
model, and the URDF generator and checker."""

"""Robot models: URDF files loaded into Pinocchio, the registry of known robots, the
closed-form two-link model, and the URDF generator and checker."""

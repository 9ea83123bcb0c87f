"""soft_quad_gait: Soft-limb kinematics (eqs. 1-12), trot, turn and crawl gaits (eqs. 13-25) and the gait_generator node."""

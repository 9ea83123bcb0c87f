"""soft_quad_sim: PyBullet model of the soft quadruped (Sec. IV, Table II), trial API and the sim node."""

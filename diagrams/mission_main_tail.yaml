description: >-
  The grasp-and-pull mission of sec. V in simulation mode: realistic sensors (IMU, GPS,
  F/T, LWR joints, vision) feed the navigation filter and the target tracker, whose
  estimates every controller and the supervisor read; the supervisor commands the
  helicopter, the arm's impedance target (in the helicopter's frame), the gripper and the
  tracker; the pole is jammed in its fixing; the plant is discrete (1 ms). The mission's
  built-in scenario (aerial_manip.mission: coupling full, the CoG in a plane and C).
diagram: mission
max_depth: 1
scenario:
  scene: {enabled: true}
  coupling: full
  arm: {q0_rad: [0.0, -0.6, 0.0, 1.2, 0.0, -0.9, 0.0]}
  impedance: {target_frame: base}

# The pole jammed far beyond its breakaway force (3000 N instead of 60 N); started at the
# hover point: the pull's force passes max_interaction_force_N: abort, the gripper opens
# (the pole stays), the arm folds and the helicopter climbs away.
mission: {start_offset_m: [0.0, 0.0, 0.0], area_offset_m: [0.0, 0.0, 0.0], settle_time_s: 0.5}
faults:
- {target: pole, kind: jam, start_s: 0.0, duration_s: .inf, magnitude: 3000.0}
duration_s: 8.0

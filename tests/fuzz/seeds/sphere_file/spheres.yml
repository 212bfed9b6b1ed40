collision_spheres:
  panda_link0:
    - center: [0.0, 0.0, 0.05]
      radius: 0.08
    - {center: [-0.08, 0.0, 0.1], radius: 0.07}
  panda_link1: []
  panda_hand:
    - center: [0.0, -0.075, 0.01]
      radius: 0.028

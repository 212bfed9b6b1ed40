collision_spheres:
 ? panœž_lk²k0:
    - cen0.02

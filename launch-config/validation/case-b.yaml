# Validation case B of physics-anchors.md: still air, constant air (rho = 1.225 kg/m³,
# g = 9.81 m/s²), a 1.25 m sphere with constant C_D 0.27, a 30 m string of 20 elements,
# a 0.25 kg radio displaced 3 m sideways, no unrolling. Closed form: terminal ascent rate
# 4.624 m/s; with the balloon held fixed and aerodynamics off, swing period 10.935 s.
radiosonde_twin:
  ros__parameters:
    seed: 1
    flight:
      atmosphere: {kind: constant, temperature_k: 288.15, pressure_pa: 101325.0, density_kgpm3: 1.225, viscosity_pas: 1.789380278077583e-5, gravity_mps2: 9.81}
      balloon:
        model: {fixed: {diameter_m: 1.25, mass_kg: 0.5228}}
        drag: {law: constant, cd: 0.27}
        attachment_offset_m: 0.0
        unwinder_mass_kg: 0.0
      string: {full_length_m: 30.0, initial_length_m: 30.0, payout_speed_mps: 0.0, elements: 20, diameter_m: 0.001, mass_per_length_kgpm: 0.0005, axial_stiffness_n: 3900.0, normal_cd: 1.2, axial_damping_s: 0.0}
      radio: {mass_kg: 0.25, drag_area_m2: 0.017, volume_m3: 0.0, attachment_offset_m: 0.0}
      wind: {kind: calm}
      parachute: null
      initial: {radio_height_m: 0.0, radio_offset_m: [3.0, 0.0]}
    node: {duration_s: 120.0}

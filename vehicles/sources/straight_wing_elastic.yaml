# GENERATED FILE -- strip-theory source of the straight-wing elastic airplane.
# Written by `python -m server.striptheory.beam -o vehicles/sources/straight_wing_elastic.yaml`
# from server.striptheory.beam.DESIGN; build the vehicle with
#   flexflight build-vehicle vehicles/sources/straight_wing_elastic.yaml -o vehicles/straight_wing_elastic.yaml
# Section lift slopes are 2D values reduced by the lifting-line factor 1/(1 + a0/(pi AR e)):
# strip theory alone has no finite-span loss.  The fin's mass is part of the fuselage lump.
# Mode shapes: symm_bending_1 2.54 Hz, anti_bending_1 7.33 Hz, symm_torsion_1 11.02 Hz, anti_torsion_1 11.23 Hz, symm_bending_2 11.89 Hz, anti_bending_2 20.04 Hz

format: flexflight-strip-source/1
name: straight_wing_elastic
description: straight-wing elastic motor glider (AR 17.8) with a conventional tail, 6 free-free beam FE modes
modes_source: 'free-free beam finite-element model of server.striptheory.beam (AirplaneFE: 32 Hermite bending/torsion elements tip to tip, fuselage and tail a rigid body at the wing centre)'
reference_surface: wing
surfaces:
  wing:
    orientation: horizontal
    mirror: true
    span: 16.0 m
    stations:
      s:
        value: [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 6.5, 7.0, 7.5, 8.0]
        unit: m
      chord:
        value: [1.2, 1.1625, 1.125, 1.0875, 1.05, 1.0125, 0.975, 0.9375, 0.9, 0.8625, 0.825, 0.7875, 0.75, 0.7125, 0.675, 0.6375, 0.6]
        unit: m
      x_le:
        value: [0.0, -0.0140625, -0.028125, -0.0421875, -0.05625, -0.0703125, -0.084375, -0.0984375, -0.1125, -0.1265625, -0.140625, -0.1546875, -0.16875, -0.1828125, -0.196875, -0.2109375, -0.225]
        unit: m
      x_ea:
        value: [-0.45, -0.45, -0.45, -0.45, -0.45, -0.45, -0.45, -0.45, -0.45, -0.45, -0.45, -0.45, -0.45, -0.45, -0.45, -0.45, -0.45]
        unit: m
      cl_alpha: 5.36 1/rad
      cl_0: 0.35
      incidence: 1.0 deg
      cm_ac: -0.08
      mass_per_length:
        value: [9.0, 8.71875, 8.4375, 8.15625, 7.875, 7.59375, 7.3125, 7.03125, 6.75, 6.46875, 6.1875, 5.90625, 5.625, 5.34375, 5.0625, 4.78125, 4.5]
        unit: kg/m
      x_mass:
        value: [-0.504, -0.5023125, -0.500625, -0.4989375, -0.49725, -0.4955625, -0.493875, -0.4921875, -0.4905, -0.4888125, -0.487125, -0.4854375, -0.48375, -0.4820625, -0.480375, -0.4786875, -0.477]
        unit: m
      pitch_inertia_per_length:
        value: [0.81, 0.736410828, 0.667419434, 0.602877502, 0.542636719, 0.486548767, 0.434465332, 0.386238098, 0.34171875, 0.300758972, 0.263210449, 0.228924866, 0.197753906, 0.169549255, 0.144162598, 0.121445618, 0.10125]
        unit: kg*m
    controls:
      aileron:
        symmetry: antisymmetric
        span:
          value: [5.0, 7.5]
          unit: m
        cl_delta: 2.4 1/rad
        e_delta:
          value: [0.09, 0.0871875, 0.084375, 0.0815625, 0.07875, 0.0759375, 0.073125, 0.0703125, 0.0675, 0.0646875, 0.061875, 0.0590625, 0.05625, 0.0534375, 0.050625, 0.0478125, 0.045]
          unit: m
  htail:
    orientation: horizontal
    mirror: true
    span: 3.2 m
    stations:
      s:
        value: [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6]
        unit: m
      chord: 0.6 m
      x_le: -4.8 m
      x_ea: -5.01 m
      cl_alpha: 4.29 1/rad
      incidence: -1.0 deg
      mass_per_length: 2.5 kg/m
    controls:
      elevator:
        symmetry: symmetric
        span:
          value: [0.0, 1.6]
          unit: m
        cl_delta: 2.5 1/rad
        e_delta: 0.06 m
    downwash:
      gradient: 0.2
      from: wing
  fin:
    orientation: vertical
    span: 1.2 m
    stations:
      s:
        value: [0.0, 0.15, 0.3, 0.45, 0.6, 0.75, 0.9, 1.05, 1.2]
        unit: m
      chord: 0.8 m
      x_le: -4.7 m
      x_ea: -4.98 m
      cl_alpha: 3.09 1/rad
    controls:
      rudder:
        span:
          value: [0.0, 1.2]
          unit: m
        cl_delta: 1.8 1/rad
        e_delta: 0.08 m
point_masses:
  fuselage:
    mass: 270.0 kg
    position:
      value: [-0.5, 0.0, 0.0]
      unit: m
    inertia:
      Ixx: 25.0 kg*m^2
      Iyy: 450.0 kg*m^2
      Izz: 460.0 kg*m^2
modes:
- name: symm_bending_1
  symmetry: symmetric
  frequency: 15.9772973 rad/s
  damping: 0.02
  generalized_mass: 18.9329891 kg*m^2
  surfaces:
    wing:
      bending:
        value: [0.0919197613, 0.0871137269, 0.0726143449, 0.0483499507, 0.0143283416, -0.0293471695, -0.082461503, -0.144671968, -0.215493739, -0.294288044, -0.380255134, -0.472435169, -0.569721762, -0.670895418, -0.774688087, -0.879896437, -0.985572024]
        unit: m
      torsion:
        value: [-0.00597604916, -0.00721405838, -0.00862777018, -0.0102304771, -0.0120307553, -0.0140314187, -0.0162282698, -0.0186085925, -0.0211493143, -0.0238147323, -0.0265536541, -0.029295731, -0.0319466546, -0.0343817119, -0.036436919, -0.0378964869, -0.0384746027]
        unit: rad
    htail:
      bending:
        value: [0.0646689771, 0.0646689771, 0.0646689771, 0.0646689771, 0.0646689771, 0.0646689771, 0.0646689771, 0.0646689771, 0.0646689771]
        unit: m
      torsion:
        value: [-0.00597604916, -0.00597604916, -0.00597604916, -0.00597604916, -0.00597604916, -0.00597604916, -0.00597604916, -0.00597604916, -0.00597604916]
        unit: rad
    fin:
      bending:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, 0.0916209588]
        unit: m
      rotation:
        value: [0.0, -0.00597604916, 0.0]
        unit: rad
- name: anti_bending_1
  symmetry: antisymmetric
  frequency: 46.0505847 rad/s
  damping: 0.02
  generalized_mass: 17.0493357 kg*m^2
  surfaces:
    wing:
      bending:
        value: [-1.39620126e-12, 0.108263112, 0.209150581, 0.298219827, 0.370702082, 0.421736844, 0.446652907, 0.441290957, 0.402357283, 0.327790775, 0.217115254, 0.0717353857, -0.104884973, -0.307250973, -0.528201998, -0.759809048, -0.995105112]
        unit: m
      torsion:
        value: [0.0, 0.0107059662, 0.0218060274, 0.032675115, 0.0426545037, 0.0510795437, 0.0573147067, 0.0607961111, 0.0610814731, 0.0579072195, 0.0512523445, 0.0414086155, 0.0290571476, 0.0153525631, 0.00201867663, -0.00853470913, -0.0130530357]
        unit: rad
    htail:
      bending:
        value: [0.0, 0.0442362628, 0.0884725257, 0.132708789, 0.176945051, 0.221181314, 0.265417577, 0.30965384, 0.353890103]
        unit: m
      torsion:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: rad
    fin:
      bending:
        value: [0.0, -0.0331771971, -0.0663543943, -0.0995315914, -0.132708789, -0.165885986, -0.199063183, -0.23224038, -0.265417577]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, 0.0]
        unit: m
      rotation:
        value: [0.221181314, 0.0, 0.0]
        unit: rad
- name: symm_torsion_1
  symmetry: symmetric
  frequency: 69.2528827 rad/s
  damping: 0.02
  generalized_mass: 10.6622978 kg*m^2
  surfaces:
    wing:
      bending:
        value: [0.0262091677, 0.0180076051, -0.00452979423, -0.0377166351, -0.0771023476, -0.117570378, -0.153537946, -0.179261018, -0.189239428, -0.178704748, -0.144156852, -0.0838931995, 0.00155373027, 0.109192841, 0.233737455, 0.368400765, 0.506683763]
        unit: m
      torsion:
        value: [0.00712046355, -0.13589804, -0.290803388, -0.455811813, -0.62868438, -0.806756251, -0.98698552, -1.16602225, -1.34029667, -1.50612354, -1.65981701, -1.79780748, -1.91674886, -2.01360189, -2.08567753, -2.13062609, -2.1463661]
        unit: rad
    htail:
      bending:
        value: [0.0586784815, 0.0586784815, 0.0586784815, 0.0586784815, 0.0586784815, 0.0586784815, 0.0586784815, 0.0586784815, 0.0586784815]
        unit: m
      torsion:
        value: [0.00712046355, 0.00712046355, 0.00712046355, 0.00712046355, 0.00712046355, 0.00712046355, 0.00712046355, 0.00712046355, 0.00712046355]
        unit: rad
    fin:
      bending:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, 0.0265651909]
        unit: m
      rotation:
        value: [0.0, 0.00712046355, 0.0]
        unit: rad
- name: anti_torsion_1
  symmetry: antisymmetric
  frequency: 70.5798513 rad/s
  damping: 0.02
  generalized_mass: 10.0177142 kg*m^2
  surfaces:
    wing:
      bending:
        value: [1.38248727e-12, 0.0113675823, 0.0217910785, 0.0311807323, 0.03946357, 0.0465956914, 0.052572039, 0.0574327686, 0.0612653205, 0.0642013777, 0.0664081404, 0.068073808, 0.0693879361, 0.0705185443, 0.0715897202, 0.072666331, 0.0737570077]
        unit: m
      torsion:
        value: [0.0, -0.162008201, -0.337085161, -0.52349788, -0.719200147, -0.92183215, -1.12872066, -1.33687877, -1.54300388, -1.74347173, -1.93432387, -2.11124424, -2.26951908, -2.40397147, -2.50885748, -2.57770472, -2.60306305]
        unit: rad
    htail:
      bending:
        value: [0.0, 0.00472331091, 0.00944662181, 0.0141699327, 0.0188932436, 0.0236165545, 0.0283398654, 0.0330631763, 0.0377864873]
        unit: m
      torsion:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: rad
    fin:
      bending:
        value: [0.0, -0.00354248318, -0.00708496636, -0.0106274495, -0.0141699327, -0.0177124159, -0.0212548991, -0.0247973823, -0.0283398654]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, 0.0]
        unit: m
      rotation:
        value: [0.0236165545, 0.0, 0.0]
        unit: rad
- name: symm_bending_2
  symmetry: symmetric
  frequency: 74.7355062 rad/s
  damping: 0.02
  generalized_mass: 6.93742719 kg*m^2
  surfaces:
    wing:
      bending:
        value: [-0.0325181094, -0.0205925115, 0.0125559052, 0.0621607306, 0.12233842, 0.186181368, 0.246005543, 0.293760999, 0.321600295, 0.322580827, 0.291451445, 0.225440264, 0.124917902, -0.00624420353, -0.160872299, -0.329597476, -0.503376939]
        unit: m
      torsion:
        value: [0.00654857319, -0.0637070815, -0.139262634, -0.219556681, -0.304195015, -0.39291504, -0.485518653, -0.581769944, -0.68125613, -0.783212751, -0.886317254, -0.988458188, -1.0864897, -1.17598133, -1.25096903, -1.30369943, -1.32432816]
        unit: rad
    htail:
      bending:
        value: [-0.00265661568, -0.00265661568, -0.00265661568, -0.00265661568, -0.00265661568, -0.00265661568, -0.00265661568, -0.00265661568, -0.00265661568]
        unit: m
      torsion:
        value: [0.00654857319, 0.00654857319, 0.00654857319, 0.00654857319, 0.00654857319, 0.00654857319, 0.00654857319, 0.00654857319, 0.00654857319]
        unit: rad
    fin:
      bending:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, -0.0321906808]
        unit: m
      rotation:
        value: [0.0, 0.00654857319, 0.0]
        unit: rad
- name: anti_bending_2
  symmetry: antisymmetric
  frequency: 125.890206 rad/s
  damping: 0.02
  generalized_mass: 16.7198846 kg*m^2
  surfaces:
    wing:
      bending:
        value: [0.0, -0.168677458, -0.283007381, -0.334205518, -0.317697174, -0.235639466, -0.098693572, 0.0733667673, 0.252577214, 0.405464875, 0.497476179, 0.498778568, 0.390598779, 0.170710634, -0.143915341, -0.519917864, -0.919139972]
        unit: m
      torsion:
        value: [0.0, -0.058054851, -0.111300918, -0.150650551, -0.169352913, -0.164088846, -0.135741728, -0.0896444691, -0.0351355561, 0.0156752382, 0.049927022, 0.0566742129, 0.0299071659, -0.028508022, -0.106493984, -0.180515904, -0.215626742]
        unit: rad
    htail:
      bending:
        value: [0.0, -0.0769773824, -0.153954765, -0.230932147, -0.30790953, -0.384886912, -0.461864294, -0.538841677, -0.615819059]
        unit: m
      torsion:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: rad
    fin:
      bending:
        value: [0.0, 0.0577330368, 0.115466074, 0.17319911, 0.230932147, 0.288665184, 0.346398221, 0.404131258, 0.461864294]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, 0.0]
        unit: m
      rotation:
        value: [-0.384886912, 0.0, 0.0]
        unit: rad
drag:
  cd0: 0.012
  oswald_efficiency: 0.9
controls:
  elevator:
    kind: surface
    min: -20 deg
    max: 15 deg
    rate_limit: 60 deg/s
  aileron:
    kind: surface
    min: -20 deg
    max: 20 deg
    rate_limit: 80 deg/s
  rudder:
    kind: surface
    min: -25 deg
    max: 25 deg
    rate_limit: 60 deg/s
  throttle:
    kind: throttle
    min: 0
    max: 1
    rate_limit: 0.5 1/s
propulsion:
  max_thrust: 900 N
  density_exponent: 0.8
  axis: [1.0, 0.0, 0.0]
  point:
    value: [0.0, 0.0, 0.0]
    unit: m
flight_condition:
  altitude: 1000 m
  mach: 0.1
envelope:
  airspeed:
    min: 15 m/s
    max: 80 m/s
  altitude:
    min: -100 m
    max: 6000 m
  alpha:
    min: -15 deg
    max: 20 deg
  beta:
    min: -20 deg
    max: 20 deg
  body_rate_max: 3 rad/s
  eta_abs_max: 2.0
sensors:
  cockpit:
    point_mass: fuselage
outline:
  fuselage:
    attached_to: fuselage
    points:
      value:
      - [1.6, 0.0, 0.35]
      - [0.2, 0.0, 0.55]
      - [-1.2, 0.0, 0.35]
      - [-5.3, 0.0, 0.0]
      - [-5.3, 0.0, -1.25]
      unit: m

# GENERATED FILE -- strip-theory source of the straight-wing elastic airplane.
# Written by `python -m flexflight.server.striptheory.beam -o vehicles/sources/straight_wing_elastic.yaml`
# from flexflight.server.striptheory.beam.DESIGN; build the vehicle with
#   flexflight build-vehicle vehicles/sources/straight_wing_elastic.yaml -o vehicles/straight_wing_elastic.yaml
# Section lift slopes are 2D values reduced by the lifting-line factor 1/(1 + a0/(pi AR e)):
# strip theory alone has no finite-span loss.  The fin's mass is part of the fuselage lump.
# Mode shapes: symm_bending_1 2.54 Hz, anti_bending_1 7.34 Hz, symm_bending_2 11.65 Hz, anti_bending_2 20.10 Hz, anti_torsion_1 27.53 Hz, symm_torsion_1 27.60 Hz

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
        value: [-0.48, -0.4790625, -0.478125, -0.4771875, -0.47625, -0.4753125, -0.474375, -0.4734375, -0.4725, -0.4715625, -0.470625, -0.4696875, -0.46875, -0.4678125, -0.466875, -0.4659375, -0.465]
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
  frequency: 15.9883915 rad/s
  damping: 0.02
  generalized_mass: 19.2957981 kg*m^2
  surfaces:
    wing:
      bending:
        value: [0.092838629, 0.0879813002, 0.073326864, 0.0488024237, 0.014415388, -0.0297302861, -0.0834176494, -0.146300724, -0.217889801, -0.297539475, -0.384441515, -0.477625736, -0.575973671, -0.678252366, -0.783179642, -0.889538647, -0.996370208]
        unit: m
      torsion:
        value: [-0.00671177694, -0.00682519647, -0.00695432306, -0.00710043743, -0.00726439267, -0.00744651847, -0.00764650614, -0.00786326948, -0.00809477454, -0.00833782851, -0.00858781347, -0.00883834438, -0.00908082025, -0.0093038211, -0.00949227741, -0.00962629496, -0.00967944551]
        unit: rad
    htail:
      bending:
        value: [0.0622329261, 0.0622329261, 0.0622329261, 0.0622329261, 0.0622329261, 0.0622329261, 0.0622329261, 0.0622329261, 0.0622329261]
        unit: m
      torsion:
        value: [-0.00671177694, -0.00671177694, -0.00671177694, -0.00671177694, -0.00671177694, -0.00671177694, -0.00671177694, -0.00671177694, -0.00671177694]
        unit: rad
    fin:
      bending:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, 0.0925030401]
        unit: m
      rotation:
        value: [0.0, -0.00671177694, 0.0]
        unit: rad
- name: anti_bending_1
  symmetry: antisymmetric
  frequency: 46.1160223 rad/s
  damping: 0.02
  generalized_mass: 17.1411538 kg*m^2
  surfaces:
    wing:
      bending:
        value: [0.0, 0.109034552, 0.210638979, 0.300347905, 0.373368085, 0.424813953, 0.449989987, 0.444714875, 0.405677045, 0.330803635, 0.219614886, 0.0735219702, -0.103993215, -0.307405813, -0.529514667, -0.762344402, -0.998885988]
        unit: m
      torsion:
        value: [0.0, 0.000808568542, 0.00164243776, 0.00244959482, 0.00317531276, 0.00376436484, 0.00416388776, 0.0043269247, 0.00421666501, 0.00381138245, 0.00311006708, 0.00213875559, 0.00095761339, -0.000331052263, -0.00157339433, -0.00255222738, -0.00297069953]
        unit: rad
    htail:
      bending:
        value: [0.0, 0.0445529387, 0.0891058774, 0.133658816, 0.178211755, 0.222764694, 0.267317632, 0.311870571, 0.35642351]
        unit: m
      torsion:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: rad
    fin:
      bending:
        value: [0.0, -0.033414704, -0.0668294081, -0.100244112, -0.133658816, -0.16707352, -0.200488224, -0.233902928, -0.267317632]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, 0.0]
        unit: m
      rotation:
        value: [0.222764694, 0.0, 0.0]
        unit: rad
- name: symm_bending_2
  symmetry: symmetric
  frequency: 73.2253542 rad/s
  damping: 0.02
  generalized_mass: 16.226035 kg*m^2
  surfaces:
    wing:
      bending:
        value: [-0.0593657936, -0.0384971146, 0.0193240281, 0.105465284, 0.209342742, 0.318608154, 0.419602794, 0.498091077, 0.540264251, 0.533971906, 0.470094969, 0.343916161, 0.156269664, -0.0858440993, -0.369619773, -0.678405155, -0.996154493]
        unit: m
      torsion:
        value: [0.00396268816, 0.00643198508, 0.00917420239, 0.0121411929, 0.0152363799, 0.0183195987, 0.0212160076, 0.0237296157, 0.0256617215, 0.026834209, 0.0271172254, 0.0264603071, 0.0249256201, 0.0227218341, 0.0202376107, 0.0180754585, 0.0170911443]
        unit: rad
    htail:
      bending:
        value: [-0.0412959356, -0.0412959356, -0.0412959356, -0.0412959356, -0.0412959356, -0.0412959356, -0.0412959356, -0.0412959356, -0.0412959356]
        unit: m
      torsion:
        value: [0.00396268816, 0.00396268816, 0.00396268816, 0.00396268816, 0.00396268816, 0.00396268816, 0.00396268816, 0.00396268816, 0.00396268816]
        unit: rad
    fin:
      bending:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, -0.0591676592]
        unit: m
      rotation:
        value: [0.0, 0.00396268816, 0.0]
        unit: rad
- name: anti_bending_2
  symmetry: antisymmetric
  frequency: 126.284945 rad/s
  damping: 0.02
  generalized_mass: 19.1970759 kg*m^2
  surfaces:
    wing:
      bending:
        value: [0.0, -0.183433641, -0.307667351, -0.363386616, -0.345821625, -0.257444946, -0.10986065, 0.0755547863, 0.268650294, 0.433382056, 0.532565414, 0.534101094, 0.417781835, 0.181194241, -0.157418745, -0.562155154, -0.991918203]
        unit: m
      torsion:
        value: [0.0, -0.0001564081, 0.00035911289, 0.00213306088, 0.00556139084, 0.0107836221, 0.0176345498, 0.025627958, 0.0339857025, 0.0417220608, 0.0477869463, 0.0512625164, 0.0515966315, 0.0488455272, 0.0438907668, 0.0385989543, 0.0359190985]
        unit: rad
    htail:
      bending:
        value: [0.0, -0.0837626622, -0.167525324, -0.251287987, -0.335050649, -0.418813311, -0.502575973, -0.586338635, -0.670101298]
        unit: m
      torsion:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: rad
    fin:
      bending:
        value: [0.0, 0.0628219966, 0.125643993, 0.18846599, 0.251287987, 0.314109983, 0.37693198, 0.439753977, 0.502575973]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, 0.0]
        unit: m
      rotation:
        value: [-0.418813311, 0.0, 0.0]
        unit: rad
- name: anti_torsion_1
  symmetry: antisymmetric
  frequency: 172.946692 rad/s
  damping: 0.02
  generalized_mass: 9.59501558 kg*m^2
  surfaces:
    wing:
      bending:
        value: [0.0, 0.00248720486, 0.00434180808, 0.00629896326, 0.0090636721, 0.0131839268, 0.0189158003, 0.0261118172, 0.034167593, 0.042058671, 0.0484872958, 0.0521362054, 0.051994016, 0.0476777811, 0.0396391474, 0.0291092037, 0.0176186734]
        unit: m
      torsion:
        value: [-6.29378706e-12, -0.159074052, -0.330926879, -0.513802636, -0.705644899, -0.904103805, -1.10654359, -1.31004818, -1.51142172, -1.7071807, -1.8935335, -2.06634327, -2.22106922, -2.35267993, -2.45552976, -2.52318253, -2.54815474]
        unit: rad
    htail:
      bending:
        value: [0.0, 0.00121423703, 0.00242847407, 0.0036427111, 0.00485694814, 0.00607118517, 0.00728542221, 0.00849965924, 0.00971389628]
        unit: m
      torsion:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: rad
    fin:
      bending:
        value: [0.0, -0.000910677776, -0.00182135555, -0.00273203333, -0.0036427111, -0.00455338888, -0.00546406666, -0.00637474443, -0.00728542221]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, 0.0]
        unit: m
      rotation:
        value: [0.00607118517, 0.0, 0.0]
        unit: rad
- name: symm_torsion_1
  symmetry: symmetric
  frequency: 173.445165 rad/s
  damping: 0.02
  generalized_mass: 9.66751981 kg*m^2
  surfaces:
    wing:
      bending:
        value: [0.00106178012, -0.00119570101, -0.00629829505, -0.0115378444, -0.0142047524, -0.0120243754, -0.00364352374, 0.0109393925, 0.0301244454, 0.0507596246, 0.0685725014, 0.0789930868, 0.0782654388, 0.0646061224, 0.0390199804, 0.005254072, -0.0317241998]
        unit: m
      torsion:
        value: [0.00978277238, -0.149694782, -0.322146205, -0.505751759, -0.698375683, -0.897588356, -1.10069041, -1.30473343, -1.50653076, -1.70265102, -1.88938763, -2.062699, -2.21811593, -2.35061541, -2.45445912, -2.52299061, -2.54836826]
        unit: rad
    htail:
      bending:
        value: [0.0456712222, 0.0456712222, 0.0456712222, 0.0456712222, 0.0456712222, 0.0456712222, 0.0456712222, 0.0456712222, 0.0456712222]
        unit: m
      torsion:
        value: [0.00978277238, 0.00978277238, 0.00978277238, 0.00978277238, 0.00978277238, 0.00978277238, 0.00978277238, 0.00978277238, 0.00978277238]
        unit: rad
    fin:
      bending:
        value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        unit: m
  point_masses:
    fuselage:
      translation:
        value: [0.0, 0.0, 0.00155091874]
        unit: m
      rotation:
        value: [0.0, 0.00978277238, 0.0]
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
  max_thrust: 1200 N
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
    max: 70 m/s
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

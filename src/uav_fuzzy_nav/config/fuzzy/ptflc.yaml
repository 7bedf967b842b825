# Path-tracking FLC (PTFLC), paper section 3.2, Table 2.
# Mamdani max-min, centroid defuzzification. Angles in degrees, positive anticlockwise
# (ENU); omega positive = turn left. Membership parameters are our choice (Figs. 14-15
# are missing); see docs/algorithm.md "Modelling choices".
name: ptflc
description: Waypoint angle and obstacle angle -> linear velocity and turn rate.
inputs:
  theta_w:
    # Angle from the UAV heading to the active waypoint, deg, wrapped to [-180, 180].
    universe: [-180.0, 180.0]
    terms:
      NL: {shape: trapezoid, params: [-180.0, -180.0, -90.0, -45.0]}
      NM: {shape: triangle,  params: [-90.0, -45.0, -15.0]}
      NS: {shape: triangle,  params: [-45.0, -15.0, 0.0]}
      Z:  {shape: triangle,  params: [-15.0, 0.0, 15.0]}
      PS: {shape: triangle,  params: [0.0, 15.0, 45.0]}
      PM: {shape: triangle,  params: [15.0, 45.0, 90.0]}
      PL: {shape: trapezoid, params: [45.0, 90.0, 180.0, 180.0]}
  theta_o2:
    # Magnitude of the obstacle angle (heading to sightline of the obstacle being left
    # behind), deg, 0..180. "lt90_far" = well short of the beam, "eq90" = on the beam,
    # "gt90_far" = well behind the beam (the obstacle is being left behind).
    universe: [0.0, 180.0]
    terms:
      lt90_far:  {shape: trapezoid, params: [0.0, 0.0, 45.0, 75.0]}
      lt90_near: {shape: triangle,  params: [45.0, 75.0, 90.0]}
      eq90:      {shape: triangle,  params: [75.0, 90.0, 105.0]}
      gt90_near: {shape: triangle,  params: [90.0, 105.0, 135.0]}
      gt90_far:  {shape: trapezoid, params: [105.0, 135.0, 180.0, 180.0]}
outputs:
  v:
    # Linear velocity, m/s, [1, 2] (Table 3); extremes symmetric about the limits.
    universe: [0.75, 2.25]
    default: 1.0
    terms:
      very_low:  {shape: triangle, params: [0.75, 1.0, 1.25]}
      low:       {shape: triangle, params: [1.0, 1.25, 1.5]}
      medium:    {shape: triangle, params: [1.25, 1.5, 1.75]}
      high:      {shape: triangle, params: [1.5, 1.75, 2.0]}
      very_high: {shape: triangle, params: [1.75, 2.0, 2.25]}
  omega:
    # Turn rate, deg/s, +-5 (Table 3); nine terms 1.25 deg/s apart, extremes symmetric
    # about +-5.
    universe: [-6.25, 6.25]
    default: 0.0
    terms:
      NG: {shape: triangle, params: [-6.25, -5.0, -3.75]}
      NL: {shape: triangle, params: [-5.0, -3.75, -2.5]}
      NM: {shape: triangle, params: [-3.75, -2.5, -1.25]}
      NS: {shape: triangle, params: [-2.5, -1.25, 0.0]}
      Z:  {shape: triangle, params: [-1.25, 0.0, 1.25]}
      PS: {shape: triangle, params: [0.0, 1.25, 2.5]}
      PM: {shape: triangle, params: [1.25, 2.5, 3.75]}
      PL: {shape: triangle, params: [2.5, 3.75, 5.0]}
      PG: {shape: triangle, params: [3.75, 5.0, 6.25]}
# Table 2, cell by cell: rows theta_o2, columns theta_w, each cell "v-term omega-term".
rules:
  rows: theta_o2
  columns: theta_w
  outputs: [v, omega]
  column_terms: [NL, NM, NS, Z, PS, PM, PL]
  table:
    lt90_far:  [high NS,      high NS,   very_high Z, very_high Z, very_high Z, high PS,   high PS]
    lt90_near: [medium NM,    high NS,   high NS,     very_high Z, high PS,     high PS,   medium PM]
    eq90:      [low NL,       medium NM, high NS,     very_high Z, high PS,     medium PM, low PL]
    gt90_near: [low NL,       low NL,    medium NM,   very_high Z, medium PM,   low PL,    low PL]
    gt90_far:  [very_low NG,  low NL,    low NL,      very_high Z, low PL,      low PL,    very_low PG]
resolution: 1001

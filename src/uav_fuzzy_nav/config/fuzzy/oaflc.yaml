# Obstacle-avoidance FLC (OAFLC), paper section 3.1, Table 1.
# Mamdani max-min, centroid defuzzification. Angles in degrees, positive anticlockwise
# (ENU); omega positive = turn left. The paper's membership figures (Figs. 10-11) are
# missing from the text: every parameter below is our choice; see docs/algorithm.md "Modelling choices".
name: oaflc
description: Obstacle distance and obstacle angle -> linear velocity and turn rate.
inputs:
  d_o:
    # Distance from the UAV to the nearest point of the obstacle, m. 0..10 m = sensing range
    # r_s (Table 3). very_close is full up to 2.5 m = r_a (1.7 m) + 0.8 m margin: the OAFLC
    # circles an obstacle where its turn rate balances v / R, which lands between close
    # and very_close; this placement keeps that equilibrium outside r_a (docs/algorithm.md).
    universe: [0.0, 10.0]
    terms:
      very_close: {shape: trapezoid, params: [0.0, 0.0, 2.5, 4.0]}
      close:      {shape: triangle,  params: [2.5, 4.0, 6.0]}
      medium:     {shape: triangle,  params: [4.0, 6.0, 8.0]}
      far:        {shape: trapezoid, params: [6.0, 8.0, 10.0, 10.0]}
  theta_o1:
    # Angle from the UAV heading to the sightline of the obstacle, deg; +-135 deg is the
    # edge of the 270 deg field of regard. There is no zero term (Table 1): NS and PS
    # both reach 0.5 dead ahead, so a centred obstacle gives omega ~ 0 (the paper's
    # "left-right confusion", section 4.1); any asymmetry grows, as the equilibrium is unstable.
    universe: [-135.0, 135.0]
    terms:
      NB: {shape: trapezoid, params: [-135.0, -135.0, -90.0, -45.0]}
      NM: {shape: triangle,  params: [-90.0, -45.0, -15.0]}
      NS: {shape: triangle,  params: [-45.0, -15.0, 15.0]}
      PS: {shape: triangle,  params: [-15.0, 15.0, 45.0]}
      PM: {shape: triangle,  params: [15.0, 45.0, 90.0]}
      PB: {shape: trapezoid, params: [45.0, 90.0, 135.0, 135.0]}
outputs:
  v:
    # Linear velocity, m/s, Table 3 range [v_min, v_max] = [1, 2]. The universe extends past
    # both limits so that the extreme terms are symmetric about them: a lone very_slow or
    # high gives a centroid of exactly 1.0 or 2.0 (centroid cannot reach a universe edge).
    universe: [0.7, 2.4]
    default: 1.0      # returned where no rule fires (cannot happen inside the universes)
    terms:
      very_slow: {shape: triangle, params: [0.7, 1.0, 1.3]}
      low:       {shape: triangle, params: [1.0, 1.3, 1.6]}
      medium:    {shape: triangle, params: [1.3, 1.6, 2.0]}
      high:      {shape: triangle, params: [1.6, 2.0, 2.4]}
  omega:
    # Turn rate, deg/s, Table 3 limit +-5 deg/s. Extremes symmetric about +-5 (see v).
    # The controller scales this to the vehicle profile's omega_max (docs/algorithm.md).
    universe: [-6.5, 6.5]
    default: 0.0
    terms:
      NB: {shape: triangle, params: [-6.5, -5.0, -3.5]}
      NM: {shape: triangle, params: [-5.0, -3.5, -1.5]}
      NS: {shape: triangle, params: [-3.5, -1.5, 0.0]}
      Z:  {shape: triangle, params: [-1.5, 0.0, 1.5]}
      PS: {shape: triangle, params: [0.0, 1.5, 3.5]}
      PM: {shape: triangle, params: [1.5, 3.5, 5.0]}
      PB: {shape: triangle, params: [3.5, 5.0, 6.5]}
# Table 1, cell by cell: rows d_o, columns theta_o1, each cell "v-term omega-term".
rules:
  rows: d_o
  columns: theta_o1
  outputs: [v, omega]
  column_terms: [NB, NM, NS, PS, PM, PB]
  table:
    far:        [high Z,         high Z,         medium PS,     medium NS,     high Z,         high Z]
    medium:     [medium Z,       medium PS,      low PM,        low NM,        medium NS,      medium Z]
    close:      [low PS,         very_slow PM,   very_slow PB,  very_slow NB,  very_slow NM,   low NS]
    very_close: [very_slow PM,   very_slow PB,   very_slow PB,  very_slow NB,  very_slow NB,   very_slow NM]
# Grid used for centroid defuzzification (points over each output universe).
resolution: 1001

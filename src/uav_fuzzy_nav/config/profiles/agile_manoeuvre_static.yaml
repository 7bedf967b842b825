# agile_manoeuvre with the static obstacles in the manoeuvre stage's candidate check
# (resolution/static_manoeuvre.py): the scan's returns as stationary points, one per metre of an
# obstacle's outline, its ends and corners, 24 kept, in place of the OAFLC's static path.
# The paper's scenario 4 is passed at 1.99 m from the cluster (r_a 1.7 m) instead of 1.04 m
# (docs/evaluation.md "Static obstacles in the manoeuvre stage").
base: agile_manoeuvre
name: agile_manoeuvre_static
description: agile_manoeuvre with the scan's returns as stationary points in the manoeuvre stage (static_resolution manoeuvre)
guidance:
  static_resolution: manoeuvre
  static_point_spacing_m: 1.0
  static_points_max: 24

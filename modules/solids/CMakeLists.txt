# Rendering solids (paper sections 3.1-3.2): B-spline tracks first; worm, shard and kd-tree
# solids follow (issue 4). The B-spline mathematics needs nothing but Eigen (private).
cubist_module(solids
  PUBLIC cubist::core
  PRIVATE Eigen3::Eigen)

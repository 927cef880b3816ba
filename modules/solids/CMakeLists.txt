# Rendering solids (paper sections 3.1-3.2): B-spline tracks, the solid type, the solids file,
# kd-tree solids from the analysis module's summed-area table. The B-spline mathematics needs
# nothing but Eigen (private).
cubist_module(solids
  PUBLIC cubist::core cubist::volume
  PRIVATE cubist::analysis Eigen3::Eigen nlohmann_json::nlohmann_json)

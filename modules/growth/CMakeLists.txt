# Field-following growth of rendering solids: the paper's time-sweeping adaptation of Jobard
# and Lefer's evenly spaced streamlines to 3D, along any vector field.
cubist_module(growth
  PUBLIC cubist::solids cubist::volume
  PRIVATE TBB::tbb)

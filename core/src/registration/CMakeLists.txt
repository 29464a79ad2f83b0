# adpro_registration: FPFH + FGR + Ceres refinement. PCL and Ceres stay private: the public
# headers speak adpro types only.
add_library(adpro_registration
  second_nearest_grid.cc
  point_spacing.cc
  kept_scratch.cc
  nearest_selection.cc
  radius_grid.cc
  pair_features.cc
  local_surface.cc
  features.cc
  feature_matching.cc
  feature_screening.cc
  fgr.cc
  compatible_hypotheses.cc
  alignment_cost.cc
  refine.cc
  feature_cache.cc
  registration.cc)
add_library(adpro::registration ALIAS adpro_registration)
target_include_directories(adpro_registration PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/..)

target_link_libraries(adpro_registration
  PUBLIC adpro::core
  PRIVATE Ceres::ceres Threads::Threads)
adpro_set_warnings(adpro_registration)
# The pair-feature loop vectorizes only with these (they change no value; pair_features.cc).
set_source_files_properties(pair_features.cc PROPERTIES COMPILE_OPTIONS "-O3;-fno-math-errno;-fno-trapping-math")
# Every matching kernel must sum the same IEEE operations on every target (FMA is part of
# aarch64's baseline and of x86-64-v3): no contraction anywhere in that file.
set_source_files_properties(feature_matching.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The screening's dot products may fuse (one FMA per term): its rounding is bounded, and
# the matches are recomputed exactly (feature_screening.h).
set_source_files_properties(feature_screening.cc PROPERTIES COMPILE_OPTIONS "-ffp-contract=fast")
# The spacing's squared distances must be the kd-tree's bits (no FMA; second_nearest_grid.h).
set_source_files_properties(second_nearest_grid.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The radius search's squared distances must be the same bits in every kernel (no FMA).
set_source_files_properties(radius_grid.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The local surface sums run in vector lanes that must give the same bits in every clone
# and in the scalar tail (no FMA; local_surface.h).
set_source_files_properties(local_surface.cc PROPERTIES COMPILE_OPTIONS "-O3;-ffp-contract=off")

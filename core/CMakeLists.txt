# adpro_core: the DDS-free library. Split by what each part links:
#   adpro_core          status, logging, geometry, clouds (Eigen, spdlog; PCL only in pcd_io.cc)
#   adpro_registration  FPFH + FGR + Ceres refinement (PCL, Ceres)
add_library(adpro_core
  src/status.cc
  src/logging.cc
  src/geometry/rotation.cc
  src/geometry/pose.cc
  src/geometry/interpolation.cc
  src/geometry/action_normalization.cc
  src/cloud/point_cloud.cc
  src/cloud/cloud_validation.cc
  src/cloud/subsample.cc
  src/cloud/pcd_io.cc
  src/cloud/voxel_grid.cc)
add_library(adpro::core ALIAS adpro_core)
target_include_directories(adpro_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(adpro_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(adpro_core
  PUBLIC Eigen3::Eigen spdlog::spdlog
  PRIVATE ${PCL_IO_LIBRARIES} ${PCL_FILTERS_LIBRARIES} ${PCL_COMMON_LIBRARIES})
adpro_set_warnings(adpro_core)

add_subdirectory(src/registration)

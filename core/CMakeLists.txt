# adpro_core: the DDS-free library. Split by what each part links:
#   adpro_core          status, logging, geometry, clouds (Eigen, spdlog; PCL only in pcd_io.cc)
#   adpro_registration  FPFH + FGR + Ceres refinement (PCL, Ceres)
add_library(adpro_core
  src/status.cc
  src/percentile.cc
  src/logging.cc
  src/geometry/rotation.cc
  src/geometry/pose.cc
  src/geometry/interpolation.cc
  src/geometry/action_normalization.cc
  src/cloud/point_cloud.cc
  src/cloud/cloud_validation.cc
  src/cloud/subsample.cc
  src/cloud/pcd_io.cc
  src/cloud/voxel_grid.cc
  src/cloud/kdtree.cc
  src/diffusion/noise_schedule.cc
  src/diffusion/chamfer_guidance.cc
  src/task/shapes.cc
  src/task/instruction.cc
  src/task/place_twin.cc)
add_library(adpro::core ALIAS adpro_core)
target_include_directories(adpro_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(adpro_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(adpro_core
  PUBLIC Eigen3::Eigen spdlog::spdlog
  PRIVATE ${PCL_IO_LIBRARIES} ${PCL_FILTERS_LIBRARIES} ${PCL_COMMON_LIBRARIES})
adpro_set_warnings(adpro_core)

# safetensors reading and writing: std + nlohmann-json only, shared by the predictor (built
# for the host's SIMD) and the tools, so it carries no SIMD flags and no PCL.
add_library(adpro_safetensors src/tensor/safetensors.cc)
add_library(adpro::safetensors ALIAS adpro_safetensors)
target_include_directories(adpro_safetensors PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(adpro_safetensors PUBLIC adpro::core PRIVATE nlohmann_json::nlohmann_json)
adpro_set_warnings(adpro_safetensors)

# The noise predictor: compiled for the host's SIMD (FASTDDS.md: AVX-512 GEMM is ~4x
# SSE2 here) and kept free of PCL headers, which crash under AVX. EIGEN_MAX_ALIGN_BYTES=16
# keeps Eigen's heap allocation identical to the SSE2 code it links with (the allocation
# helpers are inline functions that the linker merges across libraries).
set(ADPRO_PREDICTOR_ARCH "native" CACHE STRING "-march for the predictor library")
add_library(adpro_predictor
  src/predictor/predictor_config.cc
  src/predictor/point_groups.cc
  src/predictor/noise_predictor.cc
  src/predictor/dense.cc
  src/predictor/gemm_reference.cc)
add_library(adpro::predictor ALIAS adpro_predictor)
target_include_directories(adpro_predictor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(adpro_predictor PRIVATE -march=${ADPRO_PREDICTOR_ARCH})
target_compile_definitions(adpro_predictor PRIVATE EIGEN_MAX_ALIGN_BYTES=16)
# The grouping must choose the same points as PyTorch: no fused multiply-add there.
set_source_files_properties(src/predictor/point_groups.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The dense kernel: fully vectorized, with every multiply-add fused (dense.h says why).
set_source_files_properties(src/predictor/dense.cc PROPERTIES COMPILE_OPTIONS "-O3;-ffp-contract=fast;-mprefer-vector-width=512")
target_link_libraries(adpro_predictor PUBLIC adpro::core adpro::safetensors PRIVATE nlohmann_json::nlohmann_json)
adpro_set_warnings(adpro_predictor)
# GCC 12 reports false positives inside its own AVX-512 intrinsic headers when Eigen
# vectorizes small fixed-size expressions (GCC bugs 105593, 106190).
target_compile_options(adpro_predictor PRIVATE -Wno-maybe-uninitialized -Wno-uninitialized -Wno-array-bounds)

add_subdirectory(src/registration)

# The pipeline: sampler state machines and batching over requests (no DDS).
add_library(adpro_pipeline src/pipeline/denoise_job.cc src/pipeline/inc_registration.cc src/pipeline/policy.cc)
add_library(adpro::pipeline ALIAS adpro_pipeline)
target_include_directories(adpro_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(adpro_pipeline PUBLIC adpro::predictor adpro::registration adpro::core)
adpro_set_warnings(adpro_pipeline)

# Serving: model versions, admission and continuous batching over the pipeline (no DDS).
add_library(adpro_serving
  src/serving/served_model.cc
  src/serving/model_registry.cc
  src/serving/inference_engine.cc
  src/serving/latency_window.cc
  src/serving/model_repository.cc
  src/serving/model_manager.cc)
add_library(adpro::serving ALIAS adpro_serving)
target_include_directories(adpro_serving PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(adpro_serving PUBLIC adpro::pipeline Threads::Threads)
adpro_set_warnings(adpro_serving)

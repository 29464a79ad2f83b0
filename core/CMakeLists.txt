# adpro_core: the DDS-free library. Split by what each part links:
#   adpro_core          status, logging, geometry, clouds (Eigen, spdlog; PCL only in pcd_io.cc, ply_io.cc)
#   adpro_registration  FPFH + FGR + Ceres refinement (PCL, Ceres)
add_library(adpro_core
  src/status.cc
  src/percentile.cc
  src/usable_cpus.cc
  src/worker_pool.cc
  src/logging.cc
  src/geometry/rotation.cc
  src/geometry/pose.cc
  src/geometry/interpolation.cc
  src/geometry/action_normalization.cc
  src/geometry/vertical_turn.cc
  src/cloud/point_cloud.cc
  src/cloud/cloud_validation.cc
  src/cloud/subsample.cc
  src/cloud/pcd_io.cc
  src/cloud/ply_io.cc
  src/cloud/voxel_grid.cc
  src/cloud/kdtree.cc
  src/cloud/nearest_cut.cc
  src/diffusion/noise_schedule.cc
  src/diffusion/chamfer_guidance.cc
  src/task/shapes.cc
  src/task/instruction.cc
  src/task/place_twin.cc)
add_library(adpro::core ALIAS adpro_core)
target_include_directories(adpro_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# The nearest cut's counting loop vectorizes at -O3 (it only compares: every clone counts alike).
set_source_files_properties(src/cloud/nearest_cut.cc PROPERTIES COMPILE_OPTIONS -O3)
# Internal headers shared by the libraries below (cloud/nearest_cut.h, simd_clones.h,
# parallel_for.h, elapsed_ms.h).
target_include_directories(adpro_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_include_directories(adpro_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(adpro_core
  PUBLIC Eigen3::Eigen spdlog::spdlog
  PRIVATE Threads::Threads ${PCL_IO_LIBRARIES} ${PCL_FILTERS_LIBRARIES} ${PCL_COMMON_LIBRARIES})
adpro_set_warnings(adpro_core)

# safetensors reading and writing: std + nlohmann-json only, shared by the predictor (built
# for the host's SIMD) and the tools, so it carries no SIMD flags and no PCL.
add_library(adpro_safetensors src/tensor/safetensors.cc)
add_library(adpro::safetensors ALIAS adpro_safetensors)
target_include_directories(adpro_safetensors PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(adpro_safetensors PUBLIC adpro::core PRIVATE nlohmann_json::nlohmann_json)
adpro_set_warnings(adpro_safetensors)

# The noise predictor: compiled for the build's baseline target (x86-64: SSE2; aarch64:
# NEON), so that a binary runs on any CPU of its architecture, and kept free of PCL headers
# (FASTDDS.md). Only the dense kernels exist once per instruction set: dense_kernels.inc,
# compiled by dense_baseline.cc, dense_avx2.cc (-march=x86-64-v3) and dense_avx512.cc
# (-march=x86-64-v4), which include no header with inline code (the linker would merge an
# AVX-512 copy of an inline function with the baseline one); dense.cc picks the best this
# CPU runs (adpro/predictor/isa.h, docs/predictor.md "Portability"). Eigen is compiled only
# for the baseline. EIGEN_MAX_ALIGN_BYTES=16 keeps Eigen's heap allocation identical to the
# rest of the project's whatever flags a build adds (the allocation helpers are inline
# functions that the linker merges across libraries).
add_library(adpro_predictor
  src/predictor/predictor_config.cc
  src/predictor/point_groups.cc
  src/predictor/noise_predictor.cc
  src/predictor/dense.cc
  src/predictor/dense_baseline.cc
  src/predictor/gemm_reference.cc)
add_library(adpro::predictor ALIAS adpro_predictor)
target_include_directories(adpro_predictor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(adpro_predictor PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(adpro_predictor PRIVATE EIGEN_MAX_ALIGN_BYTES=16)
# The grouping must choose the same points as PyTorch: no fused multiply-add there.
set_source_files_properties(src/predictor/point_groups.cc PROPERTIES COMPILE_OPTIONS "-O3;-ffp-contract=off")
# The dense kernels: fully vectorized, every multiply-add fused where the ISA has FMA
# (dense.h says why); -fno-trapping-math (which changes no value) lets GCC vectorize the
# clamps and selects in exp.
set(ADPRO_DENSE_KERNEL_OPTIONS -O3 -ffp-contract=fast -fno-trapping-math)
set_source_files_properties(src/predictor/dense_baseline.cc PROPERTIES COMPILE_OPTIONS "${ADPRO_DENSE_KERNEL_OPTIONS}")
target_link_libraries(adpro_predictor PUBLIC adpro::core adpro::safetensors PRIVATE nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
adpro_set_warnings(adpro_predictor)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  target_sources(adpro_predictor PRIVATE src/predictor/dense_avx2.cc src/predictor/dense_avx512.cc)
  set_source_files_properties(src/predictor/dense_avx2.cc PROPERTIES
    COMPILE_OPTIONS "${ADPRO_DENSE_KERNEL_OPTIONS};-march=x86-64-v3")
  set_source_files_properties(src/predictor/dense_avx512.cc PROPERTIES
    COMPILE_OPTIONS "${ADPRO_DENSE_KERNEL_OPTIONS};-march=x86-64-v4;-mprefer-vector-width=512")
  # Benchmark B2's Eigen GEMM reference for AVX2 and AVX-512: shared modules with hidden
  # visibility, loaded with dlopen only on a CPU that runs them (gemm_reference.h). Built
  # with the predictor so the benchmark finds them; nothing else loads them.
  foreach(isa_level avx2:x86-64-v3 avx512:x86-64-v4)
    string(REPLACE ":" ";" isa_level "${isa_level}")
    list(GET isa_level 0 isa)
    list(GET isa_level 1 level)
    add_library(adpro_gemm_reference_${isa} MODULE src/predictor/gemm_reference_module.cc)
    set_target_properties(adpro_gemm_reference_${isa} PROPERTIES
      PREFIX "lib" CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
    target_compile_options(adpro_gemm_reference_${isa} PRIVATE -march=${level})
    target_compile_definitions(adpro_gemm_reference_${isa} PRIVATE EIGEN_MAX_ALIGN_BYTES=16)
    target_link_libraries(adpro_gemm_reference_${isa} PRIVATE Eigen3::Eigen)
    adpro_set_warnings(adpro_gemm_reference_${isa})
    target_compile_options(adpro_gemm_reference_${isa} PRIVATE -Wno-maybe-uninitialized -Wno-uninitialized -Wno-array-bounds)
    add_dependencies(adpro_predictor adpro_gemm_reference_${isa})
  endforeach()
  target_compile_definitions(adpro_predictor PRIVATE
    ADPRO_GEMM_REFERENCE_DIR="$<TARGET_FILE_DIR:adpro_gemm_reference_avx512>")
endif()

add_subdirectory(src/registration)

# The pipeline: sampler state machines and batching over requests (no DDS).
add_library(adpro_pipeline src/pipeline/denoise_job.cc src/pipeline/inc_registration.cc src/pipeline/policy.cc
  src/pipeline/policy_config.cc src/pipeline/policy_keys.cc
  src/pipeline/probe_start.cc src/pipeline/twin_choice.cc)
add_library(adpro::pipeline ALIAS adpro_pipeline)
target_include_directories(adpro_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(adpro_pipeline PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)  # elapsed_ms.h
target_link_libraries(adpro_pipeline PUBLIC adpro::predictor adpro::registration adpro::core PRIVATE yaml-cpp)
adpro_set_warnings(adpro_pipeline)

# Serving: model versions, admission and continuous batching over the pipeline (no DDS).
add_library(adpro_serving
  src/serving/served_model.cc
  src/serving/model_registry.cc
  src/serving/clock.cc
  src/serving/step_batcher.cc
  src/serving/adp_executor.cc
  src/serving/inference_engine.cc
  src/serving/latency_window.cc
  src/serving/model_repository.cc
  src/serving/model_manager.cc)
add_library(adpro::serving ALIAS adpro_serving)
target_include_directories(adpro_serving PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(adpro_serving PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)  # parallel_for.h
target_link_libraries(adpro_serving PUBLIC adpro::pipeline Threads::Threads)
adpro_set_warnings(adpro_serving)

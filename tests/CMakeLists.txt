include(GoogleTest)

# Small real scans committed beside the tests (PCL's test data, tests/data/README.md).
set(ADPRO_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)

# adpro_add_test(<name> SOURCES ... LIBS ...): one GoogleTest executable, its tests
# registered with ctest one by one.
function(adpro_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE ADPRO_TEST_DATA_DIR="${ADPRO_TEST_DATA_DIR}")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # tests/testing/ helpers
  adpro_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

adpro_add_test(core_status_test
  SOURCES core/logging_test.cc core/percentile_test.cc core/usable_cpus_test.cc core/random_test.cc
    core/parallel_for_test.cc
  LIBS adpro::core)
# Internal headers of core (parallel_for.h, worker_pool.h).
target_include_directories(core_status_test PRIVATE ${PROJECT_SOURCE_DIR}/core/src)

adpro_add_test(core_geometry_test
  SOURCES
    core/geometry/rotation_test.cc
    core/geometry/pose_test.cc
    core/geometry/interpolation_test.cc
    core/geometry/action_normalization_test.cc
    core/geometry/vertical_turn_test.cc
  LIBS adpro::core)

adpro_add_test(core_cloud_test
  SOURCES
    core/cloud/cloud_validation_test.cc
    core/cloud/point_cloud_test.cc
    core/cloud/subsample_test.cc
    core/cloud/kdtree_test.cc
    core/cloud/pcd_io_test.cc
    core/cloud/ply_io_test.cc
  LIBS adpro::core ${PCL_IO_LIBRARIES} ${PCL_COMMON_LIBRARIES})
# ply_io_test reads the files back with PCL's own reader, as another program would.
target_include_directories(core_cloud_test SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})

adpro_add_test(idl_serialization_test
  SOURCES idl/serialization_test.cc
  LIBS adpro::idl)

adpro_add_test(idl_wire_guard_test
  SOURCES idl/rtps_message_check_test.cc idl/checked_type_test.cc
  LIBS adpro::wire)

adpro_add_test(deploy_fastdds_profile_test
  SOURCES deploy/fastdds_profile_test.cc
  LIBS adpro::wire)
target_compile_definitions(deploy_fastdds_profile_test PRIVATE
  ADPRO_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")

adpro_add_test(core_registration_test
  SOURCES
    core/registration/features_test.cc
    core/registration/feature_matching_test.cc
    core/registration/fgr_test.cc
    core/registration/compatible_hypotheses_test.cc
    core/registration/refine_test.cc
    core/registration/registration_test.cc
    core/registration/pair_features_test.cc
    core/registration/radius_grid_test.cc
    core/registration/local_surface_test.cc
    core/registration/nearest_selection_test.cc
    core/registration/point_spacing_test.cc
    core/registration/second_nearest_grid_test.cc
    core/registration/kept_scratch_test.cc
    core/registration/alignment_cost_test.cc
  LIBS adpro::registration Ceres::ceres)
# Internal headers of the registration (pair_features.h, radius_grid.h, alignment_cost.h).
target_include_directories(core_registration_test PRIVATE ${PROJECT_SOURCE_DIR}/core/src/registration ${PROJECT_SOURCE_DIR}/core/src)
# The matching test's reference loop must not be fused into FMAs either (feature_matching.cc).
set_source_files_properties(core/registration/feature_matching_test.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# ... nor the local surface test's lane sums (local_surface.h).
set_source_files_properties(core/registration/local_surface_test.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

adpro_add_test(tools_synthetic_pairs_test
  SOURCES tools/synthetic_pairs_test.cc
  LIBS adpro::synthetic_pairs adpro::registration)
target_compile_definitions(tools_synthetic_pairs_test PRIVATE ADPRO_SHARED_DATA_DIR="${ADPRO_SHARED_DATA_DIR}")

adpro_add_test(tools_register_cli_test
  SOURCES tools/register_cli_test.cc
  LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(tools_register_cli_test PRIVATE ADPRO_REGISTER_EXE="$<TARGET_FILE:adpro-register>")
add_dependencies(tools_register_cli_test adpro-register)

adpro_add_test(tools_eval_configuration_test
  SOURCES tools/eval_configuration_test.cc
  LIBS adpro::eval_configuration)
target_compile_definitions(tools_eval_configuration_test PRIVATE ADPRO_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")

# adpro-eval's own tests: ServerProcess's RunTool, the server's config helpers for the policy.
adpro_add_test(tools_eval_cli_test
  SOURCES tools/eval_cli_test.cc
  LIBS adpro::pipeline adpro::client nlohmann_json::nlohmann_json)
target_include_directories(tools_eval_cli_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/server)
target_compile_definitions(tools_eval_cli_test PRIVATE ADPRO_EVAL_EXE="$<TARGET_FILE:adpro-eval>"
  ADPRO_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy" ADPRO_TEST_SERVER_DIR="${CMAKE_CURRENT_SOURCE_DIR}/server"
  ADPRO_SERVER_EXE="$<TARGET_FILE:adpro-server>" ADPRO_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
add_dependencies(tools_eval_cli_test adpro-eval)

adpro_add_test(core_tensor_test
  SOURCES core/tensor/safetensors_test.cc
  LIBS adpro::safetensors)

adpro_add_test(core_task_test
  SOURCES core/task/place_twin_test.cc
  LIBS adpro::core)

# Parity with PyTorch on committed golden data, and refusal of malformed models.
adpro_add_test(core_predictor_test
  SOURCES core/predictor/noise_predictor_test.cc core/predictor/point_groups_test.cc
  LIBS adpro::predictor nlohmann_json::nlohmann_json)
target_include_directories(core_predictor_test PRIVATE ${PROJECT_SOURCE_DIR}/core/src/predictor)
# The grouping's reference distances in the kernel's own operation order (no FMA).
set_source_files_properties(core/predictor/point_groups_test.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
target_compile_definitions(core_predictor_test PRIVATE
  ADPRO_DEFAULT_MODEL_DIR="${PROJECT_SOURCE_DIR}/models/adp-reference/1")

adpro_add_test(core_diffusion_test
  SOURCES core/diffusion/noise_schedule_test.cc core/diffusion/chamfer_guidance_test.cc
  LIBS adpro::core)

adpro_add_test(core_pipeline_test
  SOURCES core/pipeline/denoise_job_test.cc core/pipeline/inc_registration_test.cc core/pipeline/policy_test.cc
    core/pipeline/policy_config_test.cc core/pipeline/probe_start_test.cc core/pipeline/twin_choice_test.cc
  LIBS adpro::pipeline)
target_compile_definitions(core_pipeline_test PRIVATE
  ADPRO_DEFAULT_MODEL_DIR="${PROJECT_SOURCE_DIR}/models/adp-reference/1"
  ADPRO_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")

adpro_add_test(core_serving_test
  SOURCES core/serving/inference_engine_test.cc core/serving/model_registry_test.cc core/serving/model_manager_test.cc
  LIBS adpro::serving nlohmann_json::nlohmann_json)
target_compile_definitions(core_serving_test PRIVATE
  ADPRO_DEFAULT_MODEL_DIR="${PROJECT_SOURCE_DIR}/models/adp-reference/1")

# The batching policy alone: a fake executor on a fake clock (no model, no wall clock).
adpro_add_test(core_step_batcher_test
  SOURCES core/serving/step_batcher_test.cc
  LIBS adpro::serving)

# Integration: adpro-server as a real process, clients in the test process. Every such test
# knows where the server, its helpers, the models and the profiles are, and builds after them.
add_executable(adpro_test_crash_client server/crash_client_main.cc)
target_link_libraries(adpro_test_crash_client PRIVATE adpro_client_tools)
function(adpro_add_server_test name source)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  adpro_add_test(${name} SOURCES ${source} LIBS ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE
    ADPRO_SERVER_EXE="$<TARGET_FILE:adpro-server>"
    ADPRO_CRASH_CLIENT_EXE="$<TARGET_FILE:adpro_test_crash_client>"
    ADPRO_CLI_EXE="$<TARGET_FILE:adpro>"
    ADPRO_TASK_EXE="$<TARGET_FILE:adpro-task>"
    ADPRO_TEST_SERVER_DIR="${CMAKE_CURRENT_SOURCE_DIR}/server"
    ADPRO_MODELS_DIR="${PROJECT_SOURCE_DIR}/models"
    ADPRO_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/server)
  add_dependencies(${name} adpro-server adpro_test_crash_client adpro adpro-task)
endfunction()

adpro_add_server_test(server_denoise_service_test server/denoise_service_test.cc LIBS adpro_client_tools)
adpro_add_server_test(server_wire_hardening_test server/wire_hardening_test.cc LIBS adpro_client_tools)
adpro_add_server_test(server_model_swap_test server/model_swap_test.cc
  LIBS adpro_client_tools nlohmann_json::nlohmann_json)
adpro_add_server_test(server_security_test server/security_test.cc LIBS adpro_client_tools nlohmann_json::nlohmann_json)
adpro_add_server_test(client_adpro_cli_test client/adpro_cli_test.cc
  LIBS adpro::client nlohmann_json::nlohmann_json ${PCL_IO_LIBRARIES} ${PCL_COMMON_LIBRARIES})
# It reads the scene pictures of --save-scene back with PCL's own reader.
target_include_directories(client_adpro_cli_test SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})

# Operations (docs/operations.md): the Prometheus endpoint scraped with curl, and the
# systemd notify protocol with the test as the service manager.
adpro_add_server_test(server_metrics_test server/server_metrics_test.cc LIBS adpro_client_tools)
adpro_add_server_test(server_systemd_notifier_test server/systemd_notifier_test.cc LIBS adpro::client adpro_server_lib)

adpro_add_test(server_config_test
  SOURCES server/server_config_test.cc server/heap_arenas_test.cc
  LIBS adpro_server_lib)
target_compile_definitions(server_config_test PRIVATE ADPRO_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")

# Inputs the fuzzers found (fuzz/, docs/reliability.md "Fuzzing"), in tests/data/fuzz/.
adpro_add_test(fuzz_regression_test
  SOURCES fuzz_regressions/pcd_io_fuzz_test.cc
  LIBS adpro::core)
adpro_add_server_test(server_fleet_test server/fleet_test.cc LIBS adpro_client_tools)
adpro_add_test(client_instance_choice_test
  SOURCES client/instance_choice_test.cc
  LIBS adpro::client)
target_include_directories(client_instance_choice_test PRIVATE ${PROJECT_SOURCE_DIR}/client/src)
adpro_add_test(client_scene_picture_test
  SOURCES client/scene_picture_test.cc
  LIBS adpro_client_tools)
adpro_add_server_test(server_fleet_netns_test server/fleet_netns_test.cc LIBS adpro::client nlohmann_json::nlohmann_json)

# The installed package (cmake/AdproInstall.cmake): cmake --install into a temporary prefix, a
# controller project built on it alone with find_package(adpro_client), one request answered
# by the installed adpro-server with its installed server.yaml. Domain 227: outside
# TestDomain()'s 1-200 and every other test's. The controller is built like this tree
# (generator, compiler, sanitizers: the static libraries need the same runtime).
set(adpro_controller_args -G ${CMAKE_GENERATOR} -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER})
if(ADPRO_SANITIZE)
  list(APPEND adpro_controller_args -DCMAKE_CXX_FLAGS=-fsanitize=address,undefined
    -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=address,undefined)
endif()
add_test(NAME deploy_installed_package_test
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/installed_package_test.sh ${PROJECT_BINARY_DIR} 227
    ${adpro_controller_args})
set_tests_properties(deploy_installed_package_test PROPERTIES TIMEOUT 600 ENVIRONMENT CMAKE=${CMAKE_COMMAND})

# The generator packed for an accelerator run (train/device/) runs on its bundled libraries
# alone and writes what the build's own does.
add_test(NAME train_device_pack_test
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/train/device/pack_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(train_device_pack_test PROPERTIES TIMEOUT 300)

# Our libraries instantiate every Eigen template they call (tests/core/no_external_eigen_test.sh).
add_test(NAME core_no_external_eigen_test
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/core/no_external_eigen_test.sh
    $<TARGET_FILE:adpro_core> $<TARGET_FILE:adpro_registration> $<TARGET_FILE:adpro_predictor>
    $<TARGET_FILE:adpro_pipeline> $<TARGET_FILE:adpro_serving> $<TARGET_FILE:adpro_server_lib>
    $<TARGET_FILE:adpro_client> $<TARGET_FILE:adpro_client_tools>)

add_executable(adpro-register register_main.cc)
target_link_libraries(adpro-register PRIVATE adpro::registration CLI11::CLI11 nlohmann_json::nlohmann_json)
adpro_set_warnings(adpro-register)

# Synthetic registration pairs from real scans (benchmark B1; also used by the tests).
add_library(adpro_synthetic_pairs pairs/synthetic_pairs.cc)
add_library(adpro::synthetic_pairs ALIAS adpro_synthetic_pairs)
target_include_directories(adpro_synthetic_pairs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(adpro_synthetic_pairs PUBLIC adpro::core PRIVATE adpro::registration)
adpro_set_warnings(adpro_synthetic_pairs)

add_executable(adpro-make-pairs make_pairs_main.cc)
target_link_libraries(adpro-make-pairs PRIVATE adpro::synthetic_pairs CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(adpro-make-pairs PRIVATE ADPRO_SHARED_DATA_DIR="${ADPRO_SHARED_DATA_DIR}")
adpro_set_warnings(adpro-make-pairs)

add_executable(adpro-bench-registration bench_registration_main.cc)
target_link_libraries(adpro-bench-registration PRIVATE adpro::registration adpro::synthetic_pairs
  CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(adpro-bench-registration PRIVATE ADPRO_SHARED_DATA_DIR="${ADPRO_SHARED_DATA_DIR}")
adpro_set_warnings(adpro-bench-registration)

# Place-twin episodes for training and inspection (issue 4).
add_executable(adpro-task task_main.cc)
target_link_libraries(adpro-task PRIVATE adpro::core adpro::safetensors CLI11::CLI11 nlohmann_json::nlohmann_json)
adpro_set_warnings(adpro-task)

# Benchmark B2: the predictor's forward pass.
add_executable(adpro-bench-predictor bench_predictor_main.cc)
target_link_libraries(adpro-bench-predictor PRIVATE adpro::predictor CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(adpro-bench-predictor PRIVATE
  ADPRO_DEFAULT_MODEL_DIR="${PROJECT_SOURCE_DIR}/models/adp-reference/1")
adpro_set_warnings(adpro-bench-predictor)

# Benchmark B3: the policy on place-twin. Its configuration names are a library of their own
# so that a test can check that "adp10" is the served policy.
add_library(adpro_eval_configuration eval/configuration.cc)
add_library(adpro::eval_configuration ALIAS adpro_eval_configuration)
target_include_directories(adpro_eval_configuration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(adpro_eval_configuration PUBLIC adpro::pipeline)
adpro_set_warnings(adpro_eval_configuration)

add_executable(adpro-eval eval_main.cc)
target_link_libraries(adpro-eval PRIVATE adpro::eval_configuration CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(adpro-eval PRIVATE ADPRO_DEFAULT_MODEL_DIR="${PROJECT_SOURCE_DIR}/models/adp-reference/1"
  ADPRO_DEFAULT_POLICY_CONFIG="${PROJECT_SOURCE_DIR}/deploy/server.yaml")
adpro_set_warnings(adpro-eval)

# INC's registration per stage on place-twin episodes, with the server's policy (issue 15).
add_executable(adpro-bench-inc bench_inc_main.cc)
target_link_libraries(adpro-bench-inc PRIVATE adpro::pipeline CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(adpro-bench-inc PRIVATE ADPRO_DEFAULT_POLICY_CONFIG="${PROJECT_SOURCE_DIR}/deploy/server.yaml")
adpro_set_warnings(adpro-bench-inc)

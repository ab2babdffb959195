find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per layer keeps link times short on two cores.
add_executable(ppcm_core_tests
  test_se2.cpp
  test_model_json.cpp
  test_limb_kinematics.cpp
)
target_link_libraries(ppcm_core_tests PRIVATE ppcm::core GTest::gtest_main)
gtest_discover_tests(ppcm_core_tests DISCOVERY_TIMEOUT 60)

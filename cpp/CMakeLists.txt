# The core library: controller, kinematics, simulation and CAN backends, real-time loop.
# Sources are listed by folder; Pinocchio's heavy headers are included by one translation unit only
# (src/pinocchio_kinematics.cpp) to keep the build fast.
file(GLOB SCAPE_CORE_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
add_library(scape_core STATIC ${SCAPE_CORE_SOURCES})
target_include_directories(scape_core PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(scape_core PUBLIC Eigen3::Eigen mujoco::mujoco PRIVATE pinocchio::pinocchio)
target_compile_definitions(scape_core PUBLIC SCAPE_MUJOCO_BUILD_VERSION="${SCAPE_MUJOCO_VERSION}")
target_compile_options(scape_core PRIVATE -Wall -Wextra)
find_package(Threads REQUIRED)
target_link_libraries(scape_core PUBLIC Threads::Threads)

if(SCAPE_BUILD_PYTHON)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB SCAPE_BINDING_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bindings/*.cpp")
  pybind11_add_module(_core ${SCAPE_BINDING_SOURCES})
  target_link_libraries(_core PRIVATE scape_core)
  # Find libpinocchio (cmeel prefix) and libmujoco (mujoco package) beside the installed package,
  # from any working directory.
  set_target_properties(_core PROPERTIES
    INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib;$ORIGIN/../mujoco"
    INSTALL_RPATH_USE_LINK_PATH TRUE)
  option(SCAPE_DEV_INPLACE "Write scape/_core*.so into the source tree (development: PYTHONPATH=.)" OFF)
  if(SCAPE_DEV_INPLACE)
    set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${PROJECT_SOURCE_DIR}/scape")
  endif()
  install(TARGETS _core LIBRARY DESTINATION .)
  install(DIRECTORY "${PROJECT_SOURCE_DIR}/hardware" "${PROJECT_SOURCE_DIR}/sim" DESTINATION data)
endif()

if(SCAPE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB SCAPE_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/*.cpp")
  foreach(test_source ${SCAPE_TEST_SOURCES})
    get_filename_component(test_name "${test_source}" NAME_WE)
    add_executable(${test_name} "${test_source}")
    target_link_libraries(${test_name} PRIVATE scape_core GTest::gtest_main)
    target_compile_definitions(${test_name} PRIVATE SCAPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60)
  endforeach()
endif()

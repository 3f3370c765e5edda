cmake_minimum_required(VERSION 3.18)
project(scape LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(SCAPE_BUILD_TESTS "Build the C++ unit tests (GoogleTest, run with ctest)" OFF)
option(SCAPE_BUILD_PYTHON "Build the Python extension scape._core" ON)

find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)

# Pinocchio, Eigen and their dependencies come from the PyPI wheels (pin[build]) under the cmeel prefix.
execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
                OUTPUT_VARIABLE SCAPE_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE _cmeel_rc)
if(NOT _cmeel_rc EQUAL 0)
  message(FATAL_ERROR "python -m cmeel cmake failed: install the Python dependency pin[build]==4.1.0 first")
endif()
list(APPEND CMAKE_PREFIX_PATH "${SCAPE_CMEEL_PREFIX}")
find_package(pinocchio CONFIG REQUIRED)
find_package(Eigen3 CONFIG REQUIRED)

# MuJoCo: the headers and library of the installed mujoco wheel, so that build and runtime match.
execute_process(COMMAND "${Python_EXECUTABLE}" -c
  "import mujoco, os; print(os.path.dirname(mujoco.__file__)); print(mujoco.__version__)"
  OUTPUT_VARIABLE _mujoco_info OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _mujoco_rc)
if(NOT _mujoco_rc EQUAL 0)
  message(FATAL_ERROR "cannot import mujoco with ${Python_EXECUTABLE}: install mujoco==3.3.7 first")
endif()
string(REPLACE "\n" ";" _mujoco_info "${_mujoco_info}")
list(GET _mujoco_info 0 SCAPE_MUJOCO_DIR)
list(GET _mujoco_info 1 SCAPE_MUJOCO_VERSION)
file(GLOB _mujoco_lib "${SCAPE_MUJOCO_DIR}/libmujoco.so.${SCAPE_MUJOCO_VERSION}")
if(NOT _mujoco_lib)
  message(FATAL_ERROR "libmujoco.so.${SCAPE_MUJOCO_VERSION} not found in ${SCAPE_MUJOCO_DIR}")
endif()
add_library(mujoco::mujoco SHARED IMPORTED)
set_target_properties(mujoco::mujoco PROPERTIES
  IMPORTED_LOCATION "${_mujoco_lib}"
  INTERFACE_INCLUDE_DIRECTORIES "${SCAPE_MUJOCO_DIR}/include")
message(STATUS "SCAPE: mujoco ${SCAPE_MUJOCO_VERSION} from ${SCAPE_MUJOCO_DIR}")

if(SCAPE_BUILD_PYTHON AND NOT pybind11_DIR)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m pybind11 --cmakedir
                  OUTPUT_VARIABLE pybind11_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()

if(SCAPE_BUILD_TESTS)
  enable_testing()
endif()

add_subdirectory(cpp)

# 6-DOF dynamics core and the native lockstep loop: C++17 library, nanobind module
# quadhil._dynamics, C++ benchmark.
find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_VARIABLE nanobind_ROOT
  OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE nanobind_found)
if(NOT nanobind_found EQUAL 0)
  message(FATAL_ERROR "nanobind not found for ${Python_EXECUTABLE} (pip install nanobind)")
endif()
find_package(nanobind CONFIG REQUIRED)

add_library(quadhil_dynamics STATIC
  src/airframe.cpp
  src/attitude.cpp
  src/csv_cells.cpp
  src/hil_frame.cpp
  src/load_cell.cpp
  src/lockstep_kernel.cpp
  src/msp_reader.cpp
  src/onboard_sensors.cpp
  src/plant.cpp
  src/rigid_body.cpp
  src/rotor.cpp
  src/telemetry_cells.cpp)
# The native lockstep loop calls the emulator through its C ABI (quademu.h), by the function
# addresses of the library the Python binding loaded: the header only, no link.
target_include_directories(quadhil_dynamics PUBLIC include ${PROJECT_SOURCE_DIR}/emulator/include)
target_compile_features(quadhil_dynamics PUBLIC cxx_std_17)
set_target_properties(quadhil_dynamics PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(quadhil_dynamics PRIVATE -Wall -Wextra -Wpedantic)
endif()

nanobind_add_module(_dynamics NB_STATIC src/bindings.cpp src/attitude_bindings.cpp
                    src/kernel_bindings.cpp)
target_link_libraries(_dynamics PRIVATE quadhil_dynamics)
install(TARGETS _dynamics LIBRARY DESTINATION ${QUADHIL_PKG_DIR})

# Not installed: run from the build tree (bench/bench_dynamics.py finds it there).
add_executable(bench_dynamics bench/bench_dynamics.cpp)
target_link_libraries(bench_dynamics PRIVATE quadhil_dynamics)

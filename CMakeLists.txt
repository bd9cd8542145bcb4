# Native parts of quadhil: the simavr lockstep emulator (C ABI, loaded with ctypes) and the
# 6-DOF dynamics core (nanobind module). Both install into the Python package folder.
cmake_minimum_required(VERSION 3.18)
project(quadhil LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# Where the built libraries go inside the package (wheel root for pip, host/ for the dev setup).
set(QUADHIL_PKG_DIR quadhil)

add_subdirectory(emulator)
add_subdirectory(host/dynamics)

# quademu: the simavr harness, a shared library with a C ABI loaded by quadhil.emulator (ctypes).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SIMAVR REQUIRED IMPORTED_TARGET simavr)
pkg_check_modules(LIBELF REQUIRED IMPORTED_TARGET libelf)

add_library(quademu SHARED
  src/core.c
  src/elf.c
  src/abi.c
  src/supervise.c
  src/uart.c
  src/motors.c
  src/mpu6050.c
  src/ms5611.c
  src/ppm.c
  src/eeprom.c
  src/debug.c
  src/bridge.c
  src/boot.c
  src/adc.c
  src/profile.c
)
set_target_properties(quademu PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
target_include_directories(quademu PUBLIC include)
target_compile_options(quademu PRIVATE -Wall -Wextra -Werror)
target_link_libraries(quademu PRIVATE PkgConfig::SIMAVR PkgConfig::LIBELF m)

install(TARGETS quademu LIBRARY DESTINATION ${QUADHIL_PKG_DIR})

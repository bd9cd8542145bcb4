"""Arduino framework from Debian's arduino-core-avr, with the flags of its platform.txt."""

import sys
from os.path import isdir, join

from SCons.Script import DefaultEnvironment

env = DefaultEnvironment()
board = env.BoardConfig()

FRAMEWORK_DIR = "/usr/share/arduino/hardware/arduino/avr"
CORE_DIR = join(FRAMEWORK_DIR, "cores", board.get("build.core"))
VARIANT_DIR = join(FRAMEWORK_DIR, "variants", board.get("build.variant"))

if not isdir(CORE_DIR):
    sys.stderr.write("Error: %s missing; install the Debian package arduino-core-avr\n" % CORE_DIR)
    env.Exit(1)

machine_flags = ["-mmcu=$BOARD_MCU"]

env.Append(
    ASFLAGS=machine_flags,
    ASPPFLAGS=["-x", "assembler-with-cpp", "-flto"],
    CFLAGS=["-std=gnu11", "-fno-fat-lto-objects"],
    CCFLAGS=machine_flags + [
        "-g",
        "-Os",
        "-ffunction-sections",
        "-fdata-sections",
        "-flto",
    ],
    CXXFLAGS=[
        "-std=gnu++11",
        "-fpermissive",
        "-fno-exceptions",
        "-fno-threadsafe-statics",
        "-Wno-error=narrowing",
    ],
    CPPDEFINES=[
        ("F_CPU", "$BOARD_F_CPU"),
        ("ARDUINO", 10807),  # the IDE version Debian's core ships with
        "ARDUINO_ARCH_AVR",
        # gcc 5.4's float.h defines DECIMAL_DIG for C99 only, not C++11; WString.cpp uses it
        ("DECIMAL_DIG", "__DECIMAL_DIG__"),
    ],
    CPPPATH=[CORE_DIR, VARIANT_DIR],
    LINKFLAGS=machine_flags + [
        "-g",
        "-Os",
        "-flto",
        "-fuse-linker-plugin",
        "-Wl,--gc-sections",
    ],
    LIBS=["m"],
    # Wire, EEPROM, SPI, SoftwareSerial, found by the library dependency finder
    LIBSOURCE_DIRS=[join(FRAMEWORK_DIR, "libraries")],
)

env.Prepend(
    LIBS=[
        env.BuildLibrary(join("$BUILD_DIR", "FrameworkArduinoVariant"), VARIANT_DIR),
        env.BuildLibrary(join("$BUILD_DIR", "FrameworkArduino"), CORE_DIR),
    ]
)

"""Builder of the offline AVR platform: the official atmelavr builder's targets and outputs
(.pio/build/<env>/firmware.elf and .hex, size check, upload), with Debian's tools from PATH
instead of registry packages."""

import sys
from os.path import join

from SCons.Script import ARGUMENTS, AlwaysBuild, Builder, Default, DefaultEnvironment

env = DefaultEnvironment()

env.Replace(
    AR="avr-gcc-ar",  # the LTO-aware wrapper: plain ar would drop the LTO symbol tables
    AS="avr-as",
    CC="avr-gcc",
    CXX="avr-g++",
    GDB="avr-gdb",
    OBJCOPY="avr-objcopy",
    RANLIB="avr-gcc-ranlib",
    SIZETOOL="avr-size",
    ARFLAGS=["rc"],
    SIZEPROGREGEXP=r"^(?:\.text|\.data|\.bootloader)\s+(\d+).*",
    SIZEDATAREGEXP=r"^(?:\.data|\.bss|\.noinit)\s+(\d+).*",
    SIZECHECKCMD="$SIZETOOL -A -d $SOURCES",
    SIZEPRINTCMD="$SIZETOOL --mcu=$BOARD_MCU -C -d $SOURCES",
    PROGSUFFIX=".elf",
)

missing = [tool for tool in ("avr-gcc", "avr-g++", "avr-gcc-ar", "avr-objcopy", "avr-size")
           if not env.WhereIs(tool)]
if missing:
    sys.stderr.write("Error: %s not on PATH; install the Debian packages gcc-avr binutils-avr "
                     "avr-libc\n" % ", ".join(missing))
    env.Exit(1)

env.Append(
    BUILDERS=dict(
        ElfToHex=Builder(
            action=env.VerboseAction(
                "$OBJCOPY -O ihex -R .eeprom $SOURCES $TARGET", "Building $TARGET"),
            suffix=".hex",
        )
    )
)

# A pre: extra script may have chosen another name
if env.get("PROGNAME", "program") == "program":
    env.Replace(PROGNAME="firmware")

if not env.get("PIOFRAMEWORK"):
    sys.stderr.write("Error: this platform only supports framework = arduino\n")
    env.Exit(1)

target_elf = env.BuildProgram()
target_hex = env.ElfToHex(join("$BUILD_DIR", "${PROGNAME}"), target_elf)
env.Depends(target_hex, "checkprogsize")
target_buildprog = env.Alias("buildprog", target_hex, target_hex)

target_size = env.AddPlatformTarget(
    "size",
    target_elf,
    env.VerboseAction("$SIZEPRINTCMD", "Calculating size $SOURCE"),
    "Program Size",
    "Calculate program size",
)

env.Replace(
    UPLOADER="avrdude",
    UPLOADERFLAGS=[
        "-C", "/etc/avrdude.conf",  # Debian's avrdude package
        "-p", "$BOARD_MCU",
        "-c", "$UPLOAD_PROTOCOL",
        "-b", "$UPLOAD_SPEED",
        "-D",  # no chip erase: the stk500v2 bootloader erases each page it writes
        "-P", "$UPLOAD_PORT",
    ],
    UPLOADCMD="$UPLOADER $UPLOADERFLAGS -U flash:w:$SOURCES:i",
)
if int(ARGUMENTS.get("PIOVERBOSE", 0)):
    env.Prepend(UPLOADERFLAGS=["-v"])

env.AddPlatformTarget(
    "upload",
    target_hex,
    [
        env.VerboseAction(env.AutodetectUploadPort, "Looking for upload port..."),
        env.VerboseAction("$UPLOADCMD", "Uploading $SOURCE"),
    ],
    "Upload",
)

Default([target_buildprog, target_size])

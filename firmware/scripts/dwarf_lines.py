"""Pre-script for PlatformIO: the firmware ELF's debug information as DWARF, with the official or
the offline AVR platform.

avr-gcc 5.4's -g means STABS, which the link-time optimiser drops: the ELF carried no line table.
`quadhil profile --lines` maps cycles to source lines by the DWARF one, and with LTO the code
(and so its line table) is generated at the link: -gdwarf-4 there is enough. The code is the
same as without it; only the order of the linker's trampoline stubs differs, which nothing
calls (the code is within 128 KB, so function pointers address their functions directly), and
with it the build hash."""

from SCons.Script import Import

Import("env")

env.Append(LINKFLAGS=["-gdwarf-4"])

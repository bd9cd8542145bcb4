"""Post-script for PlatformIO: after the link, write the firmware's build hash into its slot
(quadhil.board.build_hash), before the .hex is made from the ELF."""

import sys
from os.path import join

from SCons.Script import Import

Import("env")

sys.path.insert(0, join(env.subst("$PROJECT_DIR"), "host"))
from quadhil.board import build_hash  # noqa: E402  (the repository's own copy)


def patch(target, source, env):
    digest = build_hash.patch(str(target[0]))
    print(f"build hash {digest:08x} written into {target[0]}")


env.AddPostAction("$BUILD_DIR/${PROGNAME}.elf", patch)

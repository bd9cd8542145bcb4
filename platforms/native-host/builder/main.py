"""Builder of the offline native platform: the host's gcc/g++, like the official one.
Only what `pio test -e native` needs: build the program (the test runner executes it)."""

from SCons.Script import Default, DefaultEnvironment

env = DefaultEnvironment()

# PlatformIO preloads SCons' generic cc/c++ tools; make sure they are GCC's. env.Tool() resets
# CFLAGS/CXXFLAGS, so keep what the project set.
for key in ("CC", "CXX"):
    if key in env:
        del env[key]
saved_flags = {key: env.get(key, []) for key in ("CFLAGS", "CXXFLAGS")}
env.Tool("gcc")
env.Tool("g++")
env.Append(**saved_flags)

Default([env.BuildProgram()])

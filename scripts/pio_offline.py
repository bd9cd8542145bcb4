#!/usr/bin/env python3
"""Make PlatformIO work in this repository without its registry (CI, offline machines).

1. Installs the one core package PlatformIO needs, tool-scons, from PyPI's `scons` into the
   project's core dir (.quadhil/pio/core), in the layout PlatformIO accepts as installed.
2. Writes .quadhil/pio/offline.ini, which platformio.ini picks up through `extra_configs`:
   both envs use the in-repo dev-platforms (Debian's avr-gcc and Arduino core, host g++) and
   the native tests use Debian's doctest header through a custom runner.

Idempotent and fast when nothing changed. Run it with the venv's Python (it needs platformio).
Afterwards run pio with quadhil.pio.pio_env(), or export what it prints with --print-env.
"""

import importlib.util
import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _load_pio_module():
    # By file path, not `import quadhil`: the package's __init__ may pull in compiled parts
    # that do not exist yet on a fresh checkout.
    spec = importlib.util.spec_from_file_location("quadhil_pio", ROOT / "host" / "quadhil" / "pio.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


pio = _load_pio_module()

SCONS_SHIM = """\
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from SCons.Script import main

main()
"""


def scons_pypi_version(package_version):
    """PlatformIO's tool-scons 4.41101.0 packs SCons 4.11.1 (major, then 2-digit minor, patch)."""
    major, packed, _ = package_version.split(".")
    return f"{major}.{int(packed[1:3])}.{int(packed[3:5])}"


def install_tool_scons(core_dir):
    os.environ["PLATFORMIO_CORE_DIR"] = str(core_dir)  # read by PlatformIO's package managers
    try:
        from platformio.dependencies import get_core_dependencies
        from platformio.package.manager.core import get_core_package_dir
        from platformio.package.meta import PackageMetadata, PackageSpec, PackageType
    except ImportError:
        sys.exit("error: platformio is not importable; run this with the venv's Python "
                 "(.venv/bin/python scripts/pio_offline.py)")

    if get_core_package_dir("tool-scons", auto_install=False):  # PlatformIO's own check
        return
    version = get_core_dependencies()["tool-scons"].lstrip("~^=<>")
    folder = core_dir / "packages" / "tool-scons"
    shutil.rmtree(folder, ignore_errors=True)
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
         "--no-deps", "--target", str(folder), f"scons=={scons_pypi_version(version)}"],
        check=True,
    )
    (folder / "scons.py").write_text(SCONS_SHIM)
    # Written last: a half-done install is not mistaken for a complete one.
    PackageMetadata(
        PackageType.TOOL, "tool-scons", version,
        spec=PackageSpec(owner="platformio", name="tool-scons"),  # owner is checked
    ).dump(str(folder / ".piopm"))
    (folder / "package.json").write_text(
        json.dumps({"name": "tool-scons", "version": version, "system": "*"}, indent=2) + "\n")
    if not get_core_package_dir("tool-scons", auto_install=False):
        sys.exit(f"error: PlatformIO does not accept {folder} as tool-scons {version}")
    print(f"installed tool-scons {version} into {folder}")


def offline_ini():
    platforms = pio.repo_root() / "platforms"
    return f"""\
; Written by scripts/pio_offline.py: use the in-repo dev-platforms instead of the registry.
[env:megaatmega2560]
platform = symlink://{platforms / "atmelavr-debian"}
; Any test folder makes even `pio run` install the env's test framework; custom needs nothing.
test_framework = custom

[env:native]
platform = symlink://{platforms / "native-host"}
test_framework = custom
"""


def write_if_changed(path, text):
    if path.is_file() and path.read_text() == text:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(f"wrote {path}")


def main():
    core_dir = pio.core_dir()
    core_dir.mkdir(parents=True, exist_ok=True)
    install_tool_scons(core_dir)
    write_if_changed(pio.offline_config_path(), offline_ini())
    if "--print-env" in sys.argv[1:]:
        env = pio.pio_env()
        for key in ("PLATFORMIO_CORE_DIR", "PLATFORMIO_SETTING_ENABLE_TELEMETRY",
                    "PLATFORMIO_DISABLE_UPGRADE_CHECK"):
            print(f"export {key}={shlex.quote(env[key])}")


if __name__ == "__main__":
    main()

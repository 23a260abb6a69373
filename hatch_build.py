"""Build hook: compile the constant-J RK4 step (src/nonholo_pin/sim/_rk4_kernel.cpp) into the wheel.

Header-only against the build environment's Pinocchio (libpinocchio), Eigen (cmeel-eigen) and pybind11, so the
module links no Pinocchio library. About two and a half minutes with g++ -O2. Where it does not compile (no C++
compiler, no Python headers, ...) or with ``NONHOLO_PIN_COMPILE=0``, the wheel is pure Python and the plant takes
its Python step (the same step to rounding, about 4x slower a step on the diffdrive);
``nonholo_pin.sim.compiled_step.unavailable_reason()`` says why. The build requirements are installed either way.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from hatchling.builders.hooks.plugin.interface import BuildHookInterface

SOURCE = Path("src/nonholo_pin/sim/_rk4_kernel.cpp")
# the compile definitions Pinocchio's CMake config gives its users (lib/cmake/pinocchio/pinocchioTargets.cmake),
# less PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION: header-only, nothing to link
DEFINES = ["BOOST_MPL_LIMIT_LIST_SIZE=30", "BOOST_MPL_LIMIT_VECTOR_SIZE=30", "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
           "BOOST_FUSION_INVOKE_MAX_ARITY=12"]


def _include_dirs() -> list[str]:
    import pybind11

    prefixes = [Path(p) / "cmeel.prefix" / "include" for p in sys.path if p]
    prefix = next((p for p in prefixes if (p / "pinocchio").is_dir()), None)
    if prefix is None:
        raise RuntimeError("no cmeel.prefix/include/pinocchio on the build path (build requirement libpinocchio)")
    return [str(prefix), str(prefix / "eigen3"), pybind11.get_include(), sysconfig.get_paths()["include"]]


def compile_kernel(root: Path, out_dir: Path) -> Path:
    """Compile the kernel into out_dir; returns the module's path. Raises on failure."""
    source = root / SOURCE
    digest = hashlib.sha256(source.read_bytes()).hexdigest()
    out = out_dir / ("_rk4_kernel" + sysconfig.get_config_var("EXT_SUFFIX"))
    cxx = shlex.split(os.environ.get("CXX", "c++"))
    if shutil.which(cxx[0]) is None:
        raise RuntimeError(f"no C++ compiler {cxx[0]!r} on PATH (set CXX)")
    cmd = [*cxx, "-O2", "-DNDEBUG", "-std=c++17", "-shared", "-fPIC", "-fvisibility=hidden", str(source),
           "-o", str(out), f'-DNONHOLO_PIN_KERNEL_SOURCE="{digest}"', *(f"-D{d}" for d in DEFINES),
           *(f"-I{d}" for d in _include_dirs())]
    if sys.platform == "darwin":  # Python's symbols are resolved when the interpreter loads the module
        cmd += ["-undefined", "dynamic_lookup"]
    out_dir.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{shlex.join(cmd)} failed:\n{proc.stderr[-4000:]}")
    return out


class CompiledStepHook(BuildHookInterface):
    PLUGIN_NAME = "custom"

    def initialize(self, version: str, build_data: dict) -> None:
        if self.target_name != "wheel":
            return
        root = Path(self.root)
        if version == "editable":  # a module left by an earlier editable build would outlive this one's choice
            for old in (root / SOURCE.parent).glob("_rk4_kernel*.so"):
                old.unlink()
        if os.environ.get("NONHOLO_PIN_COMPILE", "1") == "0":
            self.app.display_warning("NONHOLO_PIN_COMPILE=0: the compiled RK4 step is not built (Python step)")
            return
        # an editable install imports the package from src/: the module goes beside its source
        out_dir = root / SOURCE.parent if version == "editable" else root / "build" / "kernel"
        self.app.display_info(f"compiling the RK4 step ({SOURCE}), about two and a half minutes")
        try:
            out = compile_kernel(root, out_dir)
        except Exception as exc:  # a pure wheel still works: the plant falls back to its Python step
            self.app.display_warning(f"the compiled RK4 step was not built, the plant will use its Python step: {exc}")
            return
        build_data["pure_python"] = False
        build_data["infer_tag"] = True
        if version != "editable":
            build_data["force_include"][str(out)] = f"nonholo_pin/sim/{out.name}"

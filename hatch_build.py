"""Build hook: compile the kernels into the wheel: the constant-J RK4 step (src/nonholo_pin/sim/_rk4_kernel.cpp)
and the constant-structure control step (src/nonholo_pin/control/_control_kernel.cpp).

Header-only against the build environment's Pinocchio (libpinocchio), Eigen (cmeel-eigen) and pybind11, so the
modules link no Pinocchio library. Both compile at once (one process each), about two and a half minutes with
g++ -O2. Where one does not compile (no C++ compiler, no Python headers, ...) or with ``NONHOLO_PIN_COMPILE=0``,
the wheel goes without it: the plant takes its Python step, the controller its Python step (the same steps to
rounding, a few times slower); ``nonholo_pin.sim.compiled_step.unavailable_reason()`` and
``nonholo_pin.control.compiled_control.unavailable_reason()`` say why. The build requirements are installed either
way.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

from hatchling.builders.hooks.plugin.interface import BuildHookInterface

# each kernel's source; both include the shared model rebuild, which is part of each one's digest
SOURCES = (Path("src/nonholo_pin/sim/_rk4_kernel.cpp"), Path("src/nonholo_pin/control/_control_kernel.cpp"))
HEADER = Path("src/nonholo_pin/model/_rebuilt_model.hpp")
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


def source_digest(root: Path, source: Path) -> str:
    """sha256 of a kernel's source followed by the shared header (nonholo_pin.model.kernels.source_digest)."""
    return hashlib.sha256((root / source).read_bytes() + (root / HEADER).read_bytes()).hexdigest()


def compile_command(root: Path, source: Path, out_dir: Path) -> tuple[list[str], Path]:
    """The compiler's command for one kernel, and the module it writes into out_dir."""
    out = out_dir / (source.stem + sysconfig.get_config_var("EXT_SUFFIX"))
    cxx = shlex.split(os.environ.get("CXX", "c++"))
    if shutil.which(cxx[0]) is None:
        raise RuntimeError(f"no C++ compiler {cxx[0]!r} on PATH (set CXX)")
    cmd = [*cxx, "-O2", "-DNDEBUG", "-std=c++17", "-shared", "-fPIC", "-fvisibility=hidden", str(root / source),
           "-o", str(out), f'-DNONHOLO_PIN_KERNEL_SOURCE="{source_digest(root, source)}"', *(f"-D{d}" for d in DEFINES),
           f"-I{root / HEADER.parent.parent}", *(f"-I{d}" for d in _include_dirs())]
    if sys.platform == "darwin":  # Python's symbols are resolved when the interpreter loads the module
        cmd += ["-undefined", "dynamic_lookup"]
    return cmd, out


def compile_kernels(root: Path, out_dirs: dict[Path, Path]) -> dict[Path, Path | str]:
    """Compile each source (key) into its directory (value), all at once; source -> module path, or why it failed."""
    procs = {}
    result: dict[Path, Path | str] = {}
    for source, out_dir in out_dirs.items():
        try:
            cmd, out = compile_command(root, source, out_dir)
        except Exception as exc:
            result[source] = str(exc)
            continue
        out_dir.mkdir(parents=True, exist_ok=True)
        # the compiler's messages go to a file each: a pipe read after the other process's could fill and stall it
        log = tempfile.TemporaryFile(mode="w+")
        procs[source] = (cmd, out, log, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True))
    for source, (cmd, out, log, proc) in procs.items():
        proc.wait()
        log.seek(0)
        result[source] = out if proc.returncode == 0 else f"{shlex.join(cmd)} failed:\n{log.read()[-4000:]}"
        log.close()
    return result


class CompiledStepHook(BuildHookInterface):
    PLUGIN_NAME = "custom"

    def initialize(self, version: str, build_data: dict) -> None:
        if self.target_name != "wheel":
            return
        root = Path(self.root)
        if version == "editable":  # a module left by an earlier editable build would outlive this one's choice
            for source in SOURCES:
                for old in (root / source.parent).glob(f"{source.stem}*.so"):
                    old.unlink()
        if os.environ.get("NONHOLO_PIN_COMPILE", "1") == "0":
            self.app.display_warning("NONHOLO_PIN_COMPILE=0: the compiled steps are not built (Python steps)")
            return
        # an editable install imports the package from src/: each module goes beside its source
        out_dirs = {s: (root / s.parent if version == "editable" else root / "build" / "kernel" / s.parent.name)
                    for s in SOURCES}
        self.app.display_info(f"compiling {', '.join(map(str, SOURCES))}, about two and a half minutes")
        built = False
        for source, out in compile_kernels(root, out_dirs).items():
            if isinstance(out, str):  # the wheel still works: that step falls back to Python
                self.app.display_warning(f"{source} was not compiled, its Python step will be used: {out}")
                continue
            built = True
            if version != "editable":
                build_data["force_include"][str(out)] = f"nonholo_pin/{source.parent.name}/{out.name}"
        if built:
            build_data["pure_python"] = False
            build_data["infer_tag"] = True

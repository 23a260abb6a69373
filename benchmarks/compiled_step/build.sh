#!/usr/bin/env bash
# Build compare.py's compiled RK4 step (a measurement, not part of the library) into ./build: about a minute.
# Needs g++ and a Python with the project installed (PYTHON, default ../../.venv/bin/python); downloads the
# build-only headers cmeel-eigen and pybind11 from PyPI. Pinocchio's headers and library are the pin wheel's.
set -euo pipefail
cd "$(dirname "$0")"
PY=${PYTHON:-../../.venv/bin/python}
mkdir -p build/deps
"$PY" -m pip download -q --no-deps -d build/deps cmeel-eigen pybind11
for w in build/deps/*.whl; do
  "$PY" -c "import sys, zipfile; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])" "$w" build/deps/x
done
prefix=$("$PY" -c "import pathlib, pinocchio; print(pathlib.Path(pinocchio.__file__).resolve().parents[4])")
pyinc=$("$PY" -c "import sysconfig; print(sysconfig.get_paths()['include'])")
suffix=$("$PY" -c "import sysconfig; print(sysconfig.get_config_var('EXT_SUFFIX'))")
# the compile definitions pinocchio's CMake config gives its users (lib/cmake/pinocchio/pinocchioTargets.cmake)
defs="-DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
      -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"
# shellcheck disable=SC2086
g++ -O2 -DNDEBUG -std=c++17 -shared -fPIC kernel.cpp -o "build/compiled_rk4$suffix" $defs \
  -I"$prefix/include" -Ibuild/deps/x/cmeel.prefix/include/eigen3 -Ibuild/deps/x/pybind11/include -I"$pyinc" \
  -L"$prefix/lib" -lpinocchio_default -Wl,-rpath,"$prefix/lib"
echo "built build/compiled_rk4$suffix"

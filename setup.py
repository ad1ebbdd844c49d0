"""pip install . : the Python module `skinbank`, built by CMake, with the template it fits scans to.

    python3 -m venv --system-site-packages ~/skinbank-env     # numpy and pybind11 from Debian
    ~/skinbank-env/bin/python -m pip install --no-build-isolation .

Nothing is downloaded: --no-build-isolation builds with the setuptools Debian ships
(python3-setuptools) instead of fetching one, and the module's C++ dependencies are the Debian packages
CMake finds (scripts/deps). Environment:
  SKINBANK_BUILD_DIR   an existing CMake build folder of this checkout: only its module is built there
                       (it must be built for this interpreter's Python version); default: a fresh
                       Release build of the libraries and the module under setuptools' build folder
  SKINBANK_CMAKE_ARGS  more arguments for that fresh configuration (-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  SKINBANK_DATA        the folder holding the template (canonical_face_model.obj and
                       canonical_face_landmarks.csv), installed to <prefix>/share/skinbank where the
                       module finds it; default ../shared/data beside the checkout
"""
import glob
import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

SOURCE = os.path.dirname(os.path.abspath(__file__))
TEMPLATE_FILES = ("canonical_face_model.obj", "canonical_face_landmarks.csv")


def project_version():
    with open(os.path.join(SOURCE, "CMakeLists.txt"), encoding="utf-8") as f:
        match = re.search(r"project\(skinbank VERSION ([0-9.]+)", f.read())
    if not match:
        sys.exit("setup.py: CMakeLists.txt names no project version")
    return match.group(1)


def template_files():
    data = os.environ.get("SKINBANK_DATA") or os.path.join(SOURCE, "..", "shared", "data")
    files = [os.path.join(data, name) for name in TEMPLATE_FILES]
    for path in files:
        if not os.path.isfile(path):
            sys.exit(f"setup.py: cannot install the template: {path} does not exist "
                     "(set SKINBANK_DATA to the folder holding it)")
    return files


class CMakeBuild(build_ext):
    """Builds the module with the project's CMake build and installs it (cmake --install, component
    python) into a staging folder, from where it goes into the wheel with its type stubs."""

    def build_extension(self, ext):
        os.makedirs(self.build_temp, exist_ok=True)
        build = os.environ.get("SKINBANK_BUILD_DIR")
        if build:
            build = os.path.abspath(build)
        else:
            build = os.path.join(os.path.abspath(self.build_temp), "cmake")
            configure = ["cmake", "-S", SOURCE, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
                         f"-DPython_EXECUTABLE={sys.executable}", "-DSKINBANK_BUILD_PYTHON=ON",
                         "-DSKINBANK_BUILD_TESTS=OFF", "-DSKINBANK_BUILD_BENCHMARKS=OFF",
                         "-DSKINBANK_BUILD_MPI=OFF"]
            if shutil.which("ninja"):
                configure += ["-G", "Ninja"]
            configure += shlex.split(os.environ.get("SKINBANK_CMAKE_ARGS", ""))
            subprocess.run(configure, check=True)
        subprocess.run(["cmake", "--build", build, "--target", "skinbank_python", "--parallel"], check=True)
        staging = tempfile.mkdtemp(prefix="skinbank-module-", dir=self.build_temp)
        subprocess.run(["cmake", "--install", build, "--component", "python", "--prefix", staging],
                       check=True, stdout=subprocess.DEVNULL)
        suffix = sysconfig.get_config_var("EXT_SUFFIX")
        modules = glob.glob(os.path.join(staging, "**", "skinbank*.so"), recursive=True)
        if len(modules) != 1 or not modules[0].endswith(suffix):
            sys.exit(f"setup.py: {build} holds no module built for this Python ({sys.executable}, "
                     f"skinbank{suffix}): found {[os.path.basename(m) for m in modules]}")
        target = self.get_ext_fullpath(ext.name)
        os.makedirs(os.path.dirname(target), exist_ok=True)
        shutil.copyfile(modules[0], target)
        for stub in glob.glob(os.path.join(os.path.dirname(modules[0]), "*.pyi")):
            shutil.copyfile(stub, os.path.join(os.path.dirname(target), os.path.basename(stub)))
        shutil.rmtree(staging)


setup(
    name="skinbank",
    version=project_version(),
    description="3D skin bank: fit a face template to scans, store their skins in HDF5, reconstitute faces",
    python_requires=">=3.9",
    install_requires=["numpy"],
    ext_modules=[Extension("skinbank", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    data_files=[("share/skinbank", template_files())],
    zip_safe=False,
)

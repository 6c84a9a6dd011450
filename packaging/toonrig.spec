# PyInstaller spec: toonrig as a ONE-FOLDER desktop application (see docs/packaging.md).
#
#   pyinstaller --noconfirm --distpath packaging/dist --workpath packaging/build packaging/toonrig.spec
#
# (``bash packaging/build.sh`` does this in a build venv.) Result: ``dist/toonrig/toonrig``
# (``toonrig.exe`` on Windows; on macOS also ``dist/toonrig.app``), with the Python runtime and
# libraries under ``dist/toonrig/_internal/``. The executable is the ``toonrig`` console script:
# no arguments opens the app, ``rig`` / ``export`` / ``pose`` are the command line.
#
# Portable: paths are built with os.path, platform differences are behind sys.platform checks.
# The icon is the bundled PNG; on Windows/macOS PyInstaller converts it to .ico/.icns with
# Pillow (installed with toonrig). Put a hand-made packaging/toonrig.ico / toonrig.icns next to
# this file to use that instead.
#
# Environment:
#   TOONRIG_STAGE     a folder holding a non-editable copy of toonrig (``pip install --target``),
#                     searched first; build.sh sets it when it reuses a venv with an editable
#                     install, so the bundle never depends on the checkout.
#   TOONRIG_WINDOWED  "1": no console window on Windows/macOS (the CLI then prints nothing).
#   TOONRIG_NO_GCO    "1": leave the gco package (research-only licence) out; the bundle then
#                     labels with toonrig's own max-flow backend (build.sh --no-gco sets it).
# ruff: noqa  (a spec is executed by PyInstaller with its names predefined)

import os
import sys

from PyInstaller.utils.hooks import collect_data_files, collect_submodules

HERE = os.path.abspath(SPECPATH)  # noqa: F821 (defined by PyInstaller)
ROOT = os.path.dirname(HERE)
WINDOWS = sys.platform.startswith("win")
MACOS = sys.platform == "darwin"
STAGE = os.environ.get("TOONRIG_STAGE") or None
WINDOWED = os.environ.get("TOONRIG_WINDOWED") == "1" and (WINDOWS or MACOS)
NO_GCO = os.environ.get("TOONRIG_NO_GCO") == "1"

pathex = [STAGE] if STAGE else []
if STAGE:
    sys.path.insert(0, STAGE)  # collect_data_files below must see the staged copy too

# --- what toonrig imports lazily or through C extensions -------------------------------------
hiddenimports = [
    # the app and its solver child (the child imports the solver inside child_main; the fork
    # server preloads these by name)
    "toonrig.app.main",
    "toonrig.app.solve_process",
    "toonrig.core.solver",
    "toonrig.core.rig",
    "toonrig.core.rigfile",
    "toonrig.core.export",
    "toonrig.core.weights",
    "toonrig.app.render",
    # multiprocessing's fork server and its helper processes
    "multiprocessing.forkserver",
    "multiprocessing.resource_tracker",
    "multiprocessing.popen_forkserver",
    "multiprocessing.popen_spawn_posix",
    "multiprocessing.popen_spawn_win32",
    # graph cuts: a compiled extension, built against numpy 1's C API, which imports
    # numpy.core.multiarray (a numpy 2 compatibility shim PyInstaller does not see)
    "gco",
    "gco.gco_ext",
    "numpy.core",
    "numpy.core.multiarray",
    "numpy.core._multiarray_umath",
    # weights QP: cvxpy (imported lazily in core/weights.py) with the Clarabel solver
    "clarabel",
    "scipy.spatial",
    "scipy.spatial._ckdtree",
    "scipy.ndimage",
    "scipy.sparse.csgraph",
    "defusedxml",
    "defusedxml.ElementTree",
    # rig-file schema (core/rigschema.py): pydantic and its compiled core
    "pydantic",
    "pydantic_core",
    "PIL.Image",
    "PIL.GifImagePlugin",
    "PIL.PngImagePlugin",
    "PySide6.QtSvg",
    # compiled data costs (core/solver/kernels.py imports kernels_jit lazily; without a cache
    # folder numba refuses cache=True and the numpy code runs instead)
    "toonrig.core.solver.kernels_jit",
    "numba",
    "llvmlite",
]
# cvxpy finds its atoms, reductions and solver interfaces by import at run time. Its test
# suite and its NLP differentiation engine (sparsediffpy, which brings a second 37 MB
# OpenBLAS; imported only for nonlinear problems) are not needed.
_CVXPY_SKIP = (".tests", "nlp_solvers.diff_engine")
hiddenimports += collect_submodules(
    "cvxpy", filter=lambda name: not any(part in name for part in _CVXPY_SKIP))

if NO_GCO:
    hiddenimports = [name for name in hiddenimports if not name.startswith("gco")]

datas = []
# examples/*.svg, icons/*, toonrig.desktop, THIRD_PARTY_NOTICES.txt (shown in Help > About)
datas += collect_data_files("toonrig.resources")
# toonrig's own licence beside the notices (build.sh also copies both next to the executable)
datas += [(os.path.join(ROOT, "LICENSE"), os.path.join("toonrig", "resources"))]
datas += collect_data_files("cvxpy", excludes=["**/tests/**"])

# --- what is not needed (size) ---------------------------------------------------------------
excludes = [
    "tkinter", "_tkinter", "matplotlib", "IPython", "jupyter", "notebook", "pytest",
    "hypothesis", "mypy", "ruff", "pycpd", "pyinstrument", "sphinx", "pandas",
    "numpy.tests", "scipy.tests", "cvxpy.tests", "PIL.ImageTk", "PIL.ImageQt",
    # other cvxpy back ends: the weights QP asks for Clarabel (core/weights.py); qdldl stays
    # (cvxpy.utilities.linalg imports it)
    "scs", "osqp", "ecos", "cvxopt", "mosek", "gurobipy", "highspy", "pyscipopt",
    "torch", "jax", "cupy", "sparsediffpy",
    "cvxpy.reductions.solvers.nlp_solvers.diff_engine",
    # build tools and optional extras nothing imports at run time; leaving out setuptools and
    # pkg_resources also drops their runtime hooks (faster start)
    "setuptools", "pkg_resources", "distutils", "_distutils_hack", "numpy.distutils",
    "cffi", "pycparser", "jinja2", "markupsafe", "PySide6.scripts",
]
if NO_GCO:
    excludes += ["gco"]
# Only QtCore, QtGui, QtWidgets and QtSvg of PySide6 are used.
excludes += ["PySide6." + name for name in (
    "QtNetwork", "QtQml", "QtQuick", "QtQuickWidgets", "QtQuickControls2", "QtOpenGL",
    "QtOpenGLWidgets", "QtPdf", "QtPdfWidgets", "QtPrintSupport", "QtSql", "QtTest", "QtXml",
    "QtDBus", "QtConcurrent", "QtHelp", "QtMultimedia", "QtMultimediaWidgets", "QtSvgWidgets",
    "QtUiTools", "QtDesigner", "QtWebEngineCore", "QtWebEngineWidgets", "QtWebChannel",
    "QtWebSockets", "QtCharts", "QtDataVisualization", "QtBluetooth", "QtPositioning",
    "QtSerialPort", "QtSensors", "QtStateMachine", "QtNetworkAuth", "QtRemoteObjects",
    "QtScxml", "Qt3DCore", "Qt3DRender", "QtGraphs", "QtSpatialAudio", "QtTextToSpeech",
    "QtHttpServer", "QtLocation", "QtNfc", "QtWebView", "QtXmlPatterns", "QtAxContainer",
)]


def _icon():
    """The application icon for the executable (Windows/macOS; Linux uses the .desktop entry)."""
    native = os.path.join(HERE, "toonrig.icns" if MACOS else "toonrig.ico")
    if os.path.exists(native):
        return native
    return os.path.join(ROOT, "resources", "icons", "toonrig.png")


a = Analysis(  # noqa: F821
    [os.path.join(HERE, "launcher.py")],
    pathex=pathex,
    binaries=[],
    datas=datas,
    hiddenimports=hiddenimports,
    hookspath=[],
    hooksconfig={},
    runtime_hooks=[],
    excludes=excludes,
    noarchive=False,
    optimize=0,
)


def _wanted(dest):
    """Drop Qt's translations (7 MB): toonrig is English only and never loads a QTranslator."""
    parts = dest.replace("\\", "/").split("/")
    return not (parts[0] == "PySide6" and "translations" in parts)


a.datas = [entry for entry in a.datas if _wanted(entry[0])]
pyz = PYZ(a.pure)  # noqa: F821

exe = EXE(  # noqa: F821
    pyz,
    a.scripts,
    [],
    exclude_binaries=True,  # one-folder: libraries go next to the executable
    name="toonrig",
    debug=False,
    bootloader_ignore_signals=False,
    strip=False,
    upx=False,
    console=not WINDOWED,
    disable_windowed_traceback=False,
    argv_emulation=False,
    target_arch=None,
    codesign_identity=None,
    entitlements_file=None,
    icon=None if not (WINDOWS or MACOS) else _icon(),
)
coll = COLLECT(  # noqa: F821
    exe,
    a.binaries,
    a.datas,
    strip=False,
    upx=False,
    upx_exclude=[],
    name="toonrig",
)
if MACOS:
    app = BUNDLE(  # noqa: F821
        coll,
        name="toonrig.app",
        icon=_icon(),
        bundle_identifier="org.toonrig.toonrig",
        info_plist={"CFBundleShortVersionString": "0.1.0", "NSHighResolutionCapable": True},
    )

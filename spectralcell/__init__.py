"""spectralcell: elastic two-phase-field mechanics of animal cells with a nucleus.

Pseudo-spectral FFT operators on a periodic grid, semi-implicit time stepping,
results as labelled xarray datasets. See the README and docs/.
"""

__version__ = "0.1.0"

from . import analytic, diagnostics, setups  # noqa: E402
from .analytic import AdheredDisk  # noqa: E402
from .fft import FFTEngine  # noqa: E402
from .forces import ElasticFoundation, ForceTerm, Suppression  # noqa: E402
from .geometry import Axisymmetric, PlaneStrain, PlaneStress  # noqa: E402
from .grid import Grid  # noqa: E402
from .io import write_netcdf  # noqa: E402
from .model import Model  # noqa: E402
from .params import Cell, Material, Numerics  # noqa: E402
from .setups import Run  # noqa: E402
from .stepping import NonFiniteError, State, Stepper, integrate  # noqa: E402
from . import sweeps  # noqa: E402
from .sweeps import sweep  # noqa: E402

__all__ = ["__version__", "analytic", "diagnostics", "setups", "AdheredDisk", "FFTEngine",
           "ElasticFoundation", "ForceTerm", "Suppression", "Axisymmetric", "PlaneStrain",
           "PlaneStress", "Grid", "write_netcdf", "Model", "Cell", "Material", "Numerics", "Run",
           "NonFiniteError", "State", "Stepper", "integrate", "sweeps", "sweep"]

"""sbotlab: reproduction of Ampatzis et al., *Evolving Self-Assembly in
Autonomous Homogeneous Robots: Experiments With Two Physical Robots*."""
from . import _jaxsetup  # noqa: F401  (must run before jax is imported elsewhere)

__version__ = "0.1.0"

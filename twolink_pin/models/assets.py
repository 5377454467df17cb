"""Files shipped with twolink-pin: the URDF of the paper's arm.

Paths and constants only, so that a parser can name the bundled file without
loading Pinocchio; :func:`load_two_link` imports the model when called.
"""

from __future__ import annotations

from pathlib import Path

TYPE_CHECKING = False
if TYPE_CHECKING:  # pragma: no cover
    from .robot_model import RobotModel


def _urdf_dir() -> Path:
    """``twolink_pin/urdf`` in an installed wheel, else the repository's ``urdf/``."""
    package = Path(__file__).resolve().parent.parent
    installed = package / "urdf"
    return installed if (installed / "two_link.urdf").is_file() else package.parent / "urdf"


#: Folder of the bundled URDF files.
URDF_DIR: Path = _urdf_dir()

#: The two-link arm of Guechi et al.: point masses M1 = M2 = 1 kg at the tips,
#: L1 = L2 = 1 m, angles from the upward vertical, effort limits 100 N m.
TWO_LINK_URDF: Path = URDF_DIR / "two_link.urdf"

#: Gravity used in the paper's tables [m/s^2] (see NOTES: 10, not 9.81).
PAPER_GRAVITY: float = 10.0


def load_two_link(gravity: float = 9.81, ee_frame: str | None = None) -> RobotModel:
    """The bundled two-link arm as a :class:`RobotModel` (gravity in m/s^2)."""
    from .robot_model import RobotModel

    # The bundled file is checked by the tests; skipping the yourdfpy check saves ~1 s.
    return RobotModel.from_urdf(TWO_LINK_URDF, gravity=gravity, ee_frame=ee_frame, validate=False)

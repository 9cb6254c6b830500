"""Where the shipped assets and experiment configs live, installed or from a checkout.

A wheel carries the repository's top-level ``assets/`` and ``experiments/`` as
``arm_clac/_assets`` and ``arm_clac/_experiments`` (see ``pyproject.toml``); a source
checkout or an editable install finds them beside the package.
"""

from __future__ import annotations

from pathlib import Path

from arm_clac.errors import ConfigError

_PACKAGE = Path(__file__).resolve().parent


def _find(installed: str, checkout: str) -> Path:
    for candidate in (_PACKAGE / installed, _PACKAGE.parent / checkout):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"arm_clac data folder {checkout!r} not found beside {_PACKAGE}")


def assets_dir() -> Path:
    """Folder holding the shipped robot descriptions (MJCF, URDF)."""
    return _find("_assets", "assets")


def experiments_dir() -> Path:
    """Folder holding the shipped experiment configs (TOML)."""
    return _find("_experiments", "experiments")


def asset(name: str) -> Path:
    """Path of a shipped asset, e.g. ``asset("two_link_arm.xml")``."""
    path = assets_dir() / name
    if not path.is_file():
        names = sorted(p.name for p in assets_dir().iterdir() if p.is_file())
        raise ConfigError(f"no shipped asset {name!r}; shipped: {', '.join(names)}")
    return path


def experiment(name: str) -> Path:
    """Path of a shipped experiment config, e.g. ``experiment("case_a.toml")``."""
    path = experiments_dir() / name
    if not path.is_file():
        names = sorted(p.name for p in experiments_dir().glob("*.toml"))
        raise ConfigError(f"no shipped experiment {name!r}; shipped: {', '.join(names)}")
    return path


def experiment_file(value: str, beside: Path) -> Path:
    """A config file a sweep file names: beside it, in the working folder, or shipped.

    ``value`` is tried as a path relative to ``beside``'s folder, then as given, then as
    the name of a shipped experiment (``.toml`` added when missing).
    """
    for candidate in (beside.parent / value, Path(value)):
        if candidate.is_file():
            return candidate
    return experiment(value if value.endswith(".toml") else f"{value}.toml")


PUBLIC_PREFIX = "example-robot-data:"
"""``example-robot-data:REL``: the file REL of the optional example-robot-data package's
``robots`` folder (``pip install ".[robots]"``), e.g. ``…:ur_description/urdf/ur5_robot.urdf``."""


def public_robots() -> Path:
    """The ``robots`` folder of the installed example-robot-data package.

    Raises:
        ConfigError: the package (the ``robots`` extra) is not installed.
    """
    import importlib.metadata

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise ConfigError(
            f"{PUBLIC_PREFIX} models need the example-robot-data package: "
            "pip install 'arm-clac[robots]'"
        ) from None
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))


def resolve_model_path(model: str | Path) -> Path:
    """Resolve a user's model argument: a file, ``example-robot-data:REL`` or a shipped asset."""
    if str(model).startswith(PUBLIC_PREFIX):
        return public_robots() / str(model)[len(PUBLIC_PREFIX) :]
    p = Path(model)
    if p.is_file():
        return p
    shipped = assets_dir() / str(model)
    if shipped.is_file():
        return shipped
    return p  # the loader reports the missing file with its path

"""The installed version, in a module of its own so that no subpackage imports the root
package (which imports every layer) to read it."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("nanostage")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

"""The dataset loaders, for scripts run from the source tree: this loads the package in
python/morphgen_data (installable with `pip install ./python`) without installing it, so
`import morphgen_data` works the same either way. See python/morphgen_data/__init__.py.
"""

import importlib.util as _util
import os as _os
import sys as _sys

_pkg = _os.path.normpath(_os.path.join(_os.path.dirname(_os.path.abspath(__file__)), _os.pardir, "python", "morphgen_data"))
_spec = _util.spec_from_file_location(__name__, _os.path.join(_pkg, "__init__.py"), submodule_search_locations=[_pkg])
_module = _util.module_from_spec(_spec)
# The import system returns what sys.modules holds under this name once this file ran.
_sys.modules[__name__] = _module
_spec.loader.exec_module(_module)

"""granratchet core: shared input schema, object geometry, results format, CLI and the EDMD engine."""
__version__ = "0.1.0"

from . import kernel_cache as _kernel_cache

#: where this installation's compiled kernels live (granratchet_md.kernel_cache)
KERNEL_CACHE = _kernel_cache.configure(__version__)

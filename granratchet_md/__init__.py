"""granratchet core: shared input schema, object geometry, results format, CLI and the EDMD engine."""
__version__ = "0.1.0"

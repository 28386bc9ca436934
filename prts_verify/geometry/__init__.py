"""Exact polytopes over pycddlib (the only importer of ``cdd`` in the package)."""

from prts_verify.geometry.polytope import Facet, Polytope

__all__ = ["Facet", "Polytope"]

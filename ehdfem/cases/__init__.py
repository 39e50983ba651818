"""Case files: the TOML schema, case kinds, running them and parameter sweeps.

==================  ============================================================
module              responsibility
==================  ============================================================
``schema``          key types and table parsing (``key``, ``parse_table``, ``CaseError``)
``sections``        the section dataclasses of the case kinds and their SI builders
``kinds``           case kinds, ``Case``, parsing and loading, the key reference
``build``           the pipeline objects a case describes (bearing, contact, elastic)
``runners``         one runner per case kind, ``run_case`` and ``RUNNERS``
``summary``         summary.json: result units, the document, the table on stdout
``sweep``           parameter studies of a case file on dask.distributed
``parallel``        independent tasks on dask or serial, the LPT ideal speed-up
==================  ============================================================
"""

from .kinds import CASE_KINDS, Case, load_case, parse_case, schema_reference
from .schema import CaseError

__all__ = ["CASE_KINDS", "Case", "CaseError", "load_case", "parse_case", "schema_reference"]

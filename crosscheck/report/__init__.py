"""The validation report: every backend on one scenario, compared, plotted and judged.

The pipeline, one module per stage:

- :mod:`.runner`: run the backends (and, optionally, their convergence sweeps) in parallel
  worker processes with a progress bar; a backend that raises is recorded as failed;
- :mod:`.convergence`: the tolerance / step levels of a backend and the observed orders;
- :mod:`.metrics`: comparisons against the reference backend, events, invariants, run
  times, verdicts against :data:`crosscheck.tolerances.AGREEMENT`, external curves;
- :mod:`.overview`: the summary at the top (key facts said for what they are, agreement
  tiers and their chart, the attitude note, why the reference is the reference);
- :mod:`.sections`: the records of the sections beyond the paper (docs/model.md §10): the
  canopy's opening, the elastic riser, the wind (each only for a scenario with its table);
- :mod:`.figures`: the figures, embedded as PNG data URIs (one colour and line style per
  backend throughout), :mod:`.extension_figures`, those of the §10 sections, and
  :mod:`.all_figures`, all of them in the report's order;
- :mod:`.softness`: the data of a constraint-softness study handed to the report (drawn in
  the convergence section only when given);
- :mod:`.html`: header facts (date, git revision, versions), tables and the jinja2 page;
- :mod:`.outdir`: the report directory: its manifest, the scenario it holds, the checks
  before anything runs and the file-by-file replacement;
- :mod:`.build`: the whole report written into one directory;
- :mod:`.command`: the ``crosscheck report`` subcommand.
"""

from __future__ import annotations

__all__ = ["ReportOptions", "build_report"]


def __getattr__(name: str):
    # lazy: the CLI imports .command to build its parser; matplotlib etc. load only on use
    if name in __all__:
        from . import build

        return getattr(build, name)
    raise AttributeError(name)

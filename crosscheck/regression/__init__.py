"""Regression checks of backend runs against stored reference curves.

The store (``reports/reference/`` in this project, any directory for a user)::

    DIR/tolerances.toml            the one tolerance file (see :mod:`.tolerance_file`)
    DIR/<scenario name>/<backend>.csv    t and the reference channels, SI units
    DIR/<scenario name>/<backend>.json   metadata: scenario digest, engine, versions, date,
                                         output step, channels

:mod:`.references` reads and writes the store, :mod:`.check` turns a run and a reference into
a verdict with a readable table, :mod:`.session` plans the checks, runs them or rewrites the
references, and :mod:`.command` is ``crosscheck regress`` (its arguments and what it
prints).  The pytest-facing API is :mod:`crosscheck.testing`.  Nothing is imported here, so
that the command line registers ``regress`` without loading pandas.
"""

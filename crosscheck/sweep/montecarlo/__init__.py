"""Monte Carlo studies (``crosscheck sweep --method montecarlo``), a wing of the sweep.

:mod:`.distributions` (what a parameter is drawn from), :mod:`.draws` (the design: one
random stream per parameter), :mod:`.statistics` (estimates and their intervals, the
stopping rule), :mod:`.study` (the batches on the sweep's runner and store),
:mod:`.summary` and :mod:`.plots` (the page and its figures, in the sweep's frame:
:mod:`crosscheck.sweep.page`, :mod:`crosscheck.sweep.figure`).  Nothing here is imported
until a Monte Carlo study asks for it.
"""

"""Test machinery, not part of a production run.

Nothing in the run path imports this package unless a test asks for it:

faults -- fault injection for the reliability tests (tests/faults), driven by ``$DYNFRAC_FAULT``;
          ``dynfrac.simulation.Simulation.run`` imports it only when that variable is set and
          non-empty, and it acts through the run loop's neutral hooks (``Simulation.hooks``).
"""

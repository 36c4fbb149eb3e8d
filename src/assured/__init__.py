"""assured: correct-by-construction controllers for robotic missions, and the layer that runs them.

The package follows the architecture of Liendro & Zudaire, "Hybrid Control from Scratch: A Design
Methodology for Assured Robotic Missions": ``workspace`` (the grid every layer shares) and
``planning`` (environment LTS, fluents, FLTL, the control game and its solver).
"""

import logging

__version__ = "0.1.0"

# A library leaves the handling of its log records to the application: without this, Python's
# last-resort handler would print every warning (an Enactor's assumption violation) to stderr,
# on top of the report the caller makes of it. The ``assured`` command shows errors itself.
logging.getLogger(__name__).addHandler(logging.NullHandler())

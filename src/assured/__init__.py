"""assured: correct-by-construction controllers for robotic missions, and the layer that runs them.

The package follows the architecture of Liendro & Zudaire, "Hybrid Control from Scratch: A Design
Methodology for Assured Robotic Missions": ``workspace`` (the grid every layer shares) and
``planning`` (environment LTS, fluents, FLTL, the control game and its solver).
"""

__version__ = "0.1.0"

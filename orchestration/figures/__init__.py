"""Figures (issue #15 and the paper's Figs. 3-5), one module per picture, on shared pieces.

- ``plots``: ``uvms-cosim plot`` (Figs. 3-5; the outputs of a system run; incomplete runs), on
  ``quantities`` (a task's signals split into quantities of one unit each) and ``index`` (figures.md)
- ``vehicle``: Fig. 2, a vehicle's joints and thrusters; ``figure1``: Fig. 1, the same joint motion
  on a fixed, a heavy and light bases; ``workspace``: sections of the workspace with the CG held
- ``animation``: motion.mp4 / motion.gif; ``viewer``: the self-contained viewer.html (``viewer.html``
  is its page template)
- shared: ``runs`` (a results folder read), ``motion`` (a run at frame times), ``scene`` (the body as
  primitives in the world frame), ``drawing`` (matplotlib views of a scene), ``labels`` (number labels
  that never overlap), ``files`` (saving)

The computations they draw live in uvms.plant (``reaction``, ``workspace``).
"""

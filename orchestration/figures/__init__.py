"""Figures: the paper's Figs. 1-5, the workspace sections, the animation and the HTML viewer."""

"""Figures, tables and the HTML/Markdown report (matplotlib imported lazily, Agg backend)."""

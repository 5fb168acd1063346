"""The wing: a planar truss whose active struts are the actuators, coupled through it.

Modules are imported directly (``from atbmw_tool.wing.truss import condense``); this package
loads nothing.
"""

"""The linear-systems core: state space, frequency response, interconnection, discretization,
poles and zeros, crossings and peaks, and the scalar searches under them.

Nothing elsewhere in the package re-derives any of these. Modules are imported directly
(``from atbmw_tool.lti.freqresp import frequency_response``); this package loads nothing.
"""

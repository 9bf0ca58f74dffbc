"""The assist-as-needed controller: one module per stage of the paper's Fig. 2.

Pure computation on the samples it is handed: nothing in this package reads files,
clocks or logs, and nothing imports :mod:`gaitsym.hardware`, :mod:`gaitsym.logs` or
:mod:`gaitsym.sim` (a meta-test enforces it).
"""

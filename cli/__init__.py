"""The command-line front end (installed as ``gaitsym.cli``).

One module per verb, each with ``add_arguments(parser)`` and ``run(args) -> int``.
Verb modules parse and print only; the work happens in the library. They import heavy
modules inside ``run`` so that ``gaitsym --help`` stays fast.
"""

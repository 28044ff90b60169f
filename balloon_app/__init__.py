"""The balloon application: the UGV-tethered balloon of Wanner et al. on the generic engine.

It sits between the model library (``cosim``, src/cosim: equations, FMU cores,
bundled into the FMUs) and the engine (``orchestrator``: FMI, SSP, master,
runs, campaigns, the command frame, which knows no balloon). It owns what is
specific to this system: building its FMUs (fmus/), its shipped scenarios,
campaign specs and synthetic logs (package data), the paper's figures, the
tracking metrics of campaigns, the parameter presets, model validation
against measured logs, the hardware-in-the-loop bench, and the ``cosim``
command that puts it all on the engine's command line (balloon_app.cli).
"""

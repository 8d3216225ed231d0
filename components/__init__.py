"""The FMUs' sources (slaves, models, C sources, FMU support), installed as the package data of
``nacpg_cosim.components`` so that :mod:`nacpg_cosim.components.build` finds them in a wheel as in the
checkout."""

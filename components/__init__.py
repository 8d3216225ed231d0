"""The FMUs' sources (slaves, models, C sources, FMU support), installed as the package data of
``orchestration.components`` so that :mod:`orchestration.build` finds them in a wheel as in the
checkout."""

"""The project's components: the FMUs' sources (slaves, models, C sources, FMU support), installed
as the package data of ``nacpg_cosim.components``, and the builder of the built-in FMUs beside
them (:mod:`nacpg_cosim.components.build`, :mod:`nacpg_cosim.components.native_build`), which finds
them in a wheel as in the checkout and gives ``orchestrate`` its locator of named FMUs
(:class:`~nacpg_cosim.components.build.BuiltinLocator`)."""

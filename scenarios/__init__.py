"""The example scenarios, installed as the package data of ``orchestration.scenarios``
(``orchestrate example`` lists and copies them)."""

"""SSP both ways: what ``export-ssp`` writes for other tools, and SSP files run, validated and swept."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from lxml import etree

from nacpg_cosim.orchestration import cli

pytestmark = pytest.mark.integration

SCENARIOS = Path(__file__).parents[2] / "scenarios"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
      "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}


def exported_ssd(package: Path) -> etree._Element:
    with zipfile.ZipFile(package) as archive:
        return etree.fromstring(archive.read("SystemStructure.ssd"))


def test_the_export_names_identifiers_steps_for_each_tool_and_says_what_it_leaves_out(tmp_path, fmu_dir, capsys):
    """OMSimulator refuses 'paper-initial-gait' as a name and reads the step only from its own
    annotation, libcosim only from OSP's; fmpy's read_ssd validates the file against the schema."""
    from fmpy.ssp.ssd import read_ssd

    package = tmp_path / "pig.ssp"
    assert cli.main(["export-ssp", str(SCENARIOS / "paper-initial-gait.yaml"), str(package),
                     "--fmu-dir", str(fmu_dir)]) == 0
    assert "the 1 event(s) of the scenario are not in the package" in capsys.readouterr().err
    root = exported_ssd(package)
    system = root.find("ssd:System", NS)
    assert root.get("name") == system.get("name") == "paper_initial_gait"
    assert "'paper-initial-gait'" in root.get("description")
    assert "its 1 timed event(s) are not in the package" in system.get("description")
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert (experiment.get("startTime"), experiment.get("stopTime")) == ("0.0", "20.0")
    assert experiment.find(".//osp:FixedStepAlgorithm", NS).get("baseStepSize") == "0.01"
    master = system.find("ssd:Annotations/ssc:Annotation[@type='org.openmodelica']//oms:FixedStepMaster", NS)
    assert master.get("stepSize") == "0.01"
    units = {unit.get("name"): dict(unit.find("ssc:BaseUnit", NS).attrib)
             for unit in root.iterfind("ssd:Units/ssc:Unit", NS)}
    assert units["rad"] == {"rad": "1"} and units["m/s"] == {"m": "1", "s": "-1"}
    theta = system.find(".//ssd:Component[@name='cpg']//ssd:Connector[@name='theta_1']/ssc:Real", NS)
    assert theta.get("unit") == "rad"
    assert read_ssd(str(package)).system.name == "paper_initial_gait"

"""documentation/index.html of a built-in FMU, generated from its modelDescription.xml.

Every built-in FMU (pythonfmu and native, FMI 2.0 and 3.0) carries this page: what the model is (the
description and the docstrings of its fmu_src modules, which hold the equations), its default
experiment, the delta rule, its units and its variables. The variables table is variable_rows() of
the FMU's own model description, the function docs/fmu_variables.py renders docs/fmu-variables.md
with, so the page, the XML and the docs cannot disagree; nothing of it is written by hand.

    variable_rows(xml)       (name, causality, variability, type, unit, start, description, vr), in XML order
    index_html(xml)          the page for that model description (FMI 2.0 or 3.0)
"""
from __future__ import annotations

import ast
import html
import xml.etree.ElementTree as ET
from pathlib import Path

from ..fmu_src import smc

COLUMNS = ("name", "causality", "variability", "type", "unit", "start", "description", "vr")
FMU_SRC = Path(smc.__file__).resolve().parent
SCRIPTS = {  # model -> (its physics module, its FMU class module), the docstrings shown
    "PneumaticCylinder": ("cylinder.py", "pneumatic_cylinder.py"),
    "SlidingModeController": ("smc.py", "sliding_mode_controller.py"),
    "SignalSource": ("signal_math.py", "signal_source.py"),
    "PneumaticRig": ("rig.py", "pneumatic_rig.py"),
}
COMMAND_UNITS = (
    "y is in mm and M in kg, as in the paper, so a force M*y'' is in mN. The valve command u has no "
    "physical unit: it is declared 1 (the paper's command unit), and so is what is counted in it: the "
    "plant's disturbance d, disturbance_amplitude and u_quantum, the controller's p, fs, u_max (and ff, fp "
    "per mm/s and mm). The plant's gain and the controller's gain_nominal are a force per unit command (mN), "
    "the friction F is in mN, q1, q2 (the input gain Q of eq. 8a per unit command) and w in mm/s2, so that "
    "u = w/q1 is a command. The SignalSource's values are declared 1: they take the unit of the input they "
    "drive (mm for the controller's r).")
DELTA_RULE = (f"The controller's boundary layer delta starts at {smc.START_CONTROLLER.delta:g} mm/s: "
              f"{smc.DELTA_RULE}. The paper's value is one setting away: delta = {smc.PAPER_CONTROLLER.delta:g}.")
KINDS = ("The same model is built as a pythonfmu FMU (FMI 2.0) and as native C FMUs (FMI 2.0 and 3.0) that "
         "compute the same values, bit for bit; the text below names the FMI 2.0 calls.")


def _fmi3(root: ET.Element) -> bool:
    return root.get("fmiVersion", "").startswith("3.")


def variable_rows(xml: bytes) -> list[tuple]:
    """The variables of a model description as strings (None where absent), in XML order.

    FMI 2.0 keeps type, start and unit on the child element, FMI 3.0 on the variable; absent
    causality and variability are FMI's defaults, local and continuous.
    """
    root = ET.fromstring(xml)
    rows = []
    for var in root.find("ModelVariables"):
        typed = var if _fmi3(root) else var[0]
        rows.append((var.get("name"), var.get("causality", "local"), var.get("variability", "continuous"),
                     typed.tag, typed.get("unit"), typed.get("start"), var.get("description"),
                     var.get("valueReference")))
    return rows


def _docstring(module: str) -> str:
    return ast.get_docstring(ast.parse((FMU_SRC / module).read_text(encoding="utf-8"))) or ""


def _prose(text: str) -> str:
    """A docstring as HTML: indented blocks (the equations) as <pre>, the rest as paragraphs."""
    parts = []
    for block in text.split("\n\n"):
        lines = block.splitlines()
        if lines and all(line.startswith("    ") or not line.strip() for line in lines):
            parts.append("<pre>" + html.escape("\n".join(line[4:] for line in lines)) + "</pre>")
        elif block.strip() and not block.startswith("Standard library"):  # a note for developers
            parts.append("<p>" + html.escape(" ".join(line.strip() for line in lines)) + "</p>")
    return "\n".join(parts)


def _table(headings, rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headings)
    body = "\n".join("<tr>" + "".join(f"<td>{html.escape('' if c is None else str(c))}</td>" for c in row) + "</tr>"
                     for row in rows)
    return f"<table>\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n</table>"


def _units(root: ET.Element) -> str:
    rows = []
    for unit in root.findall("UnitDefinitions/Unit"):
        base = unit.find("BaseUnit")
        attributes = {} if base is None else dict(base.attrib)
        factor = attributes.pop("factor", "1")
        si = " ".join(f"{k}^{v}" if v != "1" else k for k, v in attributes.items()) or "1 (none)"
        rows.append((unit.get("name"), si, factor))
    return _table(("unit", "SI base units", "factor to SI"), rows)


def index_html(xml: bytes) -> bytes:
    """documentation/index.html for the built-in FMU with this model description."""
    root = ET.fromstring(xml)
    name = root.get("modelName")
    physics, script = SCRIPTS[name]
    exp = root.find("DefaultExperiment")
    experiment = "none" if exp is None else ", ".join(f"{k} = {v}" for k, v in exp.attrib.items())
    title = html.escape(f"{name} (FMI {root.get('fmiVersion')})")
    page = f"""<!DOCTYPE html>
<html lang="en">
<head><meta charset="utf-8"><title>{title}</title></head>
<body>
<h1>{title}</h1>
<p>{html.escape(root.get("description", ""))}</p>
<p>Generated by pneucosim from this FMU's modelDescription.xml and the sources of the model
(fmu_src/{physics}, fmu_src/{script}).</p>
<h2 id="model">The model and its equations</h2>
{_prose(_docstring(physics))}
<h2 id="fmu">The FMU</h2>
<p>{html.escape(KINDS)}</p>
{_prose(_docstring(script))}
<h2 id="defaults">Default experiment and the delta rule</h2>
<p>DefaultExperiment: {html.escape(experiment)} (seconds).</p>
<p>{html.escape(DELTA_RULE)}</p>
<h2 id="units">Units</h2>
<p>{html.escape(COMMAND_UNITS)}</p>
{_units(root)}
<h2 id="variables">Variables</h2>
{_table(COLUMNS, variable_rows(xml))}
</body>
</html>
"""
    return page.encode("utf-8")

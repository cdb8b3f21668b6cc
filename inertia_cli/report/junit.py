"""JUnit XML for ``inertia qualify --junit``: one test case per sensor and check.

Layout (the common denominator of GitLab, Jenkins and GitHub test reporters): a
``<testsuites>`` root, one ``<testsuite>`` per sensor (``name`` = sensor id), one
``<testcase classname="<sensor id>" name="<check>">`` per check. A ``fail`` check carries a
``<failure type="fail">``, an ``error`` check an ``<error type="error">``; a ``marginal`` check
passes with a ``MARGINAL:`` line in ``<system-out>`` unless the spec sets
``marginal_is_failure``, in which case it is a ``<failure type="marginal">``. Output is
deterministic (no timestamps; ``time="0"``).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from typing import Any

__all__ = ["junit_xml"]

_BAD_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f]")


def _clean(text: Any) -> str:
    return _BAD_XML.sub("?", str(text))


def junit_xml(summary: Mapping[str, Any]) -> str:
    """Render an ``inertia.qualify/1`` summary as JUnit XML text."""
    marginal_fails = bool(summary.get("spec", {}).get("marginal_is_failure", False))
    totals = {"tests": 0, "failures": 0, "errors": 0}
    root = ET.Element("testsuites", name=_clean(summary.get("spec", {}).get("name") or "inertia qualify"))
    for sensor in summary.get("sensors", []):
        sid = _clean(sensor["id"])
        suite = ET.SubElement(root, "testsuite", name=sid)
        props = ET.SubElement(suite, "properties")
        for key in ("file", "sha256", "seed", "status"):
            ET.SubElement(props, "property", name=key, value=_clean(sensor.get(key)))
        counts = {"tests": 0, "failures": 0, "errors": 0}
        for check in sensor.get("checks", []):
            case = ET.SubElement(suite, "testcase", classname=sid, name=_clean(check["check"]),
                                 file=_clean(sensor.get("file", "")), time="0")
            counts["tests"] += 1
            status, msg = check["status"], _clean(check.get("message", ""))
            if status == "fail" or (status == "marginal" and marginal_fails):
                el = ET.SubElement(case, "failure", message=msg, type=status)
                el.text = msg
                counts["failures"] += 1
            elif status == "error":
                el = ET.SubElement(case, "error", message=msg, type="error")
                el.text = msg
                counts["errors"] += 1
            elif status == "marginal":
                ET.SubElement(case, "system-out").text = f"MARGINAL: {msg}"
            else:
                ET.SubElement(case, "system-out").text = msg
        for k, v in counts.items():
            suite.set(k, str(v))
            totals[k] += v
        suite.set("skipped", "0")
        suite.set("time", "0")
    for k, v in totals.items():
        root.set(k, str(v))
    root.set("time", "0")
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"

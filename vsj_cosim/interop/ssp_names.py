"""The XML namespaces, element prefixes and fixed names of the SSP 1.0 packages we write and read.

The element prefixes ssd:/ssc:/ssv:/osp: are fixed on purpose: libcosim and ECOS match the literal
prefixed names (boost property_tree and pugixml do not resolve XML namespaces).
"""
from __future__ import annotations

from xml.etree import ElementTree as ET

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "vsj": "urn:vsj-cosim:ssp-annotations:1",
}
OSP_ANNOTATION = "com.opensimulationplatform"
VSJ_ANNOTATION = "org.vsj-cosim"
# One parameter-set name for every component: ECOS merges the bindings of all components by set
# name and applies exactly one named set (ecos --parameterSet / EcosSimulation.init(parameter_set=)).
PARAMETER_SET = "scenario"
SSD_NAME = "SystemStructure.ssd"

for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


def qname(prefixed: str) -> str:
    """A prefixed name ("ssd:System") in the {namespace}local form ElementTree matches."""
    prefix, local = prefixed.split(":")
    return f"{{{NS[prefix]}}}{local}"

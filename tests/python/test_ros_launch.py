"""The launch files at least parse (Jazzy's `launch`/`launch_ros` are not on PyPI, so they are not run).

Checked: the Python launch file compiles and defines generate_launch_description
with the documented arguments; the XML launch file is well-formed and declares
the same arguments and the node; the params file they use parses and targets
every node name (`/**`).
"""

import ast
import xml.etree.ElementTree as ET

from conftest import ROOT


def test_python_launch_file_parses():
    src = (ROOT / "launch" / "myolattice.launch.py").read_text()
    tree = ast.parse(src)
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in funcs
    declared = {
        c.args[0].value
        for c in ast.walk(tree)
        if isinstance(c, ast.Call) and getattr(c.func, "id", "") == "DeclareLaunchArgument"
    }
    assert {"namespace", "model", "params_file"} <= declared
    compile(src, "myolattice.launch.py", "exec")


def test_xml_launch_file_parses():
    root = ET.parse(ROOT / "launch" / "myolattice.launch.xml").getroot()
    assert root.tag == "launch"
    args = {a.get("name") for a in root.findall("arg")}
    assert {"namespace", "model", "params_file"} <= args
    node = root.find("node")
    assert node.get("pkg") == "myolattice" and node.get("exec") == "myolattice"
    assert node.get("namespace") == "$(var namespace)"
    params = node.findall("param")
    assert any(p.get("from") == "$(var params_file)" for p in params)
    assert any(p.get("name") == "model" for p in params)


def test_params_file_is_ros_yaml():
    import yaml  # PyYAML comes with the ROS wheels (launch_ros and rclpy use it)

    d = yaml.safe_load((ROOT / "config" / "myolattice.params.yaml").read_text())
    p = d["/**"]["ros__parameters"]
    assert p["state_rate"] == 1000.0 and p["frame_id"] == "soleus"

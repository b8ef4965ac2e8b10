"""The launch files at least parse (Jazzy's `launch`/`launch_ros` are not on PyPI, so they are not run).

Checked: the Python launch file compiles, defines generate_launch_description with the
documented arguments, and, run against stand-ins of launch/launch_ros, builds the documented
node (namespace, params file, model, demo); the XML launch file is well-formed and declares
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


def test_python_launch_file_builds_the_documented_node(tmp_path, monkeypatch):
    """Executes the Python launch file against minimal stand-ins of launch/launch_ros (not on PyPI)
    and checks the node it would start: package, executable, namespace, params file and model."""
    import importlib.util
    import sys
    import types

    created = {}

    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return context[self.name]

    class DeclareLaunchArgument:
        def __init__(self, name, default_value="", description=""):
            self.name, self.default_value = name, default_value

    class OpaqueFunction:
        def __init__(self, function):
            self.function = function

    class LaunchDescription(list):
        pass

    def node(**kw):
        created.update(kw)
        return kw

    share = tmp_path / "share" / "myolattice"
    stubs = {
        "launch": types.SimpleNamespace(LaunchDescription=LaunchDescription),
        "launch.actions": types.SimpleNamespace(DeclareLaunchArgument=DeclareLaunchArgument,
                                                OpaqueFunction=OpaqueFunction),
        "launch.substitutions": types.SimpleNamespace(LaunchConfiguration=LaunchConfiguration),
        "launch_ros": types.SimpleNamespace(),
        "launch_ros.actions": types.SimpleNamespace(Node=node),
        "ament_index_python": types.SimpleNamespace(),
        "ament_index_python.packages": types.SimpleNamespace(get_package_share_directory=lambda p: str(share)),
    }
    for name, mod in stubs.items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location("myolattice_launch", ROOT / "launch" / "myolattice.launch.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    ld = mod.generate_launch_description()
    defaults = {a.name: a.default_value for a in ld if isinstance(a, DeclareLaunchArgument)}
    assert defaults["params_file"] == str(share / "config" / "myolattice.params.yaml")
    opaque = [a for a in ld if isinstance(a, OpaqueFunction)]
    assert len(opaque) == 1
    context = dict(defaults, namespace="/leg/left", model="/data/soleus.yaml", demo="true")
    opaque[0].function(context)
    assert created["package"] == "myolattice" and created["executable"] == "myolattice"
    assert created["namespace"].perform(context) == "/leg/left"
    assert created["arguments"] == ["--demo"]
    params = created["parameters"]
    assert params[0].perform(context) == defaults["params_file"]
    assert params[1] == {"model": "/data/soleus.yaml"}

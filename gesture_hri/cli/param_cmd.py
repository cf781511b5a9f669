"""`gesture-hri param get|set NODE NAME [VALUE]`: a node's parameters through its ROS 2 parameter services.

The counterpart of `ros2 param get/set` (ros2cli is not installed): calls
``/NODE/get_parameters`` and ``/NODE/set_parameters`` (rcl_interfaces). VALUE is
parsed as YAML (``0.9``, ``5``, ``true``, ``text``); an integer given for a
double parameter is taken as that double (``-1`` sets -1.0); a refused value
prints the node's reason and exits 1.
"""
import sys

import rclpy
import yaml
from rclpy.exceptions import NameValidationException
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters

from gesture_hri.cli.arg_types import positive_float
from gesture_hri.errors import one_line
from gesture_hri.ros.tool_node import tool_node
from gesture_hri.yaml_file import yaml_problem

_FIELDS = {
    ParameterType.PARAMETER_BOOL: "bool_value",
    ParameterType.PARAMETER_INTEGER: "integer_value",
    ParameterType.PARAMETER_DOUBLE: "double_value",
    ParameterType.PARAMETER_STRING: "string_value",
    ParameterType.PARAMETER_BYTE_ARRAY: "byte_array_value",
    ParameterType.PARAMETER_BOOL_ARRAY: "bool_array_value",
    ParameterType.PARAMETER_INTEGER_ARRAY: "integer_array_value",
    ParameterType.PARAMETER_DOUBLE_ARRAY: "double_array_value",
    ParameterType.PARAMETER_STRING_ARRAY: "string_array_value",
}


def register(subparsers):
    p = subparsers.add_parser("param", help="get or set a node's parameter (ROS 2 parameter services)")
    sub = p.add_subparsers(dest="action", required=True)
    get = sub.add_parser("get", help="print a parameter's value")
    get.add_argument("node", help="node name, e.g. decision or /decision")
    get.add_argument("name", help="parameter name")
    set_ = sub.add_parser("set", help="set a parameter (takes effect at once if the node accepts it)")
    set_.add_argument("node")
    set_.add_argument("name")
    set_.add_argument("value", help="new value, parsed as YAML (0.9, 5, true, text)")
    for parser in (get, set_):
        parser.add_argument("--timeout", type=positive_float, default=10.0,
                            help="seconds to wait for the node's service")
        parser.set_defaults(func=run)


def to_parameter_value(value) -> ParameterValue:
    """A Python value (bool, int, float, str or a list of one of them) as a ParameterValue."""
    v = ParameterValue()
    if isinstance(value, bool):
        v.type, v.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, str):
        v.type, v.string_value = ParameterType.PARAMETER_STRING, value
    elif isinstance(value, list) and value and all(isinstance(x, type(value[0])) for x in value):
        kind = {bool: ParameterType.PARAMETER_BOOL_ARRAY, int: ParameterType.PARAMETER_INTEGER_ARRAY,
                float: ParameterType.PARAMETER_DOUBLE_ARRAY, str: ParameterType.PARAMETER_STRING_ARRAY}
        if type(value[0]) not in kind:
            raise ValueError(f"unsupported parameter value {value!r}")
        v.type = kind[type(value[0])]
        setattr(v, _FIELDS[v.type], value)
    else:
        raise ValueError(f"unsupported parameter value {value!r} (bool, int, float, str or a uniform list)")
    return v


def from_parameter_value(v: ParameterValue):
    """The Python value of a ParameterValue (None when not set)."""
    if v.type == ParameterType.PARAMETER_NOT_SET:
        return None
    value = getattr(v, _FIELDS[v.type])
    return list(value) if v.type >= ParameterType.PARAMETER_BYTE_ARRAY else value


def _as_declared_type(value, current: ParameterValue | None):
    """``5`` for a double parameter means 5.0 (YAML reads it as an integer); other types are left to the node."""
    if current is None or isinstance(value, bool):
        return value
    if current.type == ParameterType.PARAMETER_DOUBLE and isinstance(value, int):
        return float(value)
    if (current.type == ParameterType.PARAMETER_DOUBLE_ARRAY and isinstance(value, list)
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)):
        return [float(x) for x in value]
    return value


def _call(node, srv_type, service: str, request, timeout: float):
    client = node.create_client(srv_type, service)
    if not client.wait_for_service(timeout_sec=timeout):
        raise RuntimeError(f"service {service} not available (is the node running on this ROS_DOMAIN_ID?)")
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        raise RuntimeError(f"no answer from {service} within {timeout:g} s")
    return future.result()


def run(args) -> int:
    node_name = "/" + args.node.lstrip("/")
    try:
        with tool_node("gesture_hri_param") as node:
            if args.action == "get":
                response = _call(node, GetParameters, f"{node_name}/get_parameters",
                                 GetParameters.Request(names=[args.name]), args.timeout)
                value = from_parameter_value(response.values[0]) if response.values else None
                if value is None:
                    print(f"{node_name}: parameter '{args.name}' not set", file=sys.stderr)
                    return 1
                print(value)
                return 0
            try:
                value = yaml.safe_load(args.value)
            except yaml.YAMLError as exc:
                raise ValueError(f"value {args.value!r} is not YAML ({yaml_problem(exc)})") from None
            response = _call(node, GetParameters, f"{node_name}/get_parameters",
                             GetParameters.Request(names=[args.name]), args.timeout)
            value = to_parameter_value(_as_declared_type(value, response.values[0] if response.values else None))
            request = SetParameters.Request(parameters=[Parameter(name=args.name, value=value)])
            result = _call(node, SetParameters, f"{node_name}/set_parameters", request, args.timeout).results[0]
            if not result.successful:
                print(f"{node_name}: setting '{args.name}' refused: {result.reason}", file=sys.stderr)
                return 1
            print(f"{node_name}: {args.name} = {from_parameter_value(value)}")
            return 0
    except (RuntimeError, ValueError, NameValidationException) as exc:  # (a node or parameter name rclpy refuses)
        print(f"gesture-hri param: error: {one_line(exc)}", file=sys.stderr)
        return 1

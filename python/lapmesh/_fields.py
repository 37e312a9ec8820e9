"""A request's fields as the JSON the HTTP API takes. The in-process functions and the client
both send their keyword arguments through here: the request layer (requests/ in C++, or the
server) parses them, so every default, range and message is the CLI's and the server's. Pure
Python; NumPy values are converted by duck typing (no NumPy import)."""
import json

from ._errors import ParameterError


def _plain(value):
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return value.tolist()
    if isinstance(value, (tuple, set, frozenset)):
        return list(value)
    if isinstance(value, range):
        return list(value)
    raise TypeError(type(value).__name__)


def fields(**given):
    """The JSON object of the fields given (None: absent, so the request layer's default)."""
    body = {}
    for name, value in given.items():
        if value is None:
            continue
        name = name.rstrip("_")  # lambda_ is "lambda"
        try:
            json.dumps(value, allow_nan=False, default=_plain)
        except ValueError:
            raise ParameterError(f"{name} must be finite, got {value!r}") from None
        except TypeError as e:
            raise ParameterError(f"{name} cannot be a {e}") from None
        body[name] = value
    return json.dumps(body, allow_nan=False, default=_plain)


def handles(items, rest_positions=None):
    """Edit handles as the request takes them, [{"vertex", "position"[, "region"]}], from a
    mapping {vertex: (x, y, z)}, pairs (vertex, (x, y, z)), triples (vertex, (x, y, z), region:
    the radius of the vertices that move with it), or bare vertex ids (then at their rest
    position, rest_positions[vertex], for an Editor that is given targets per move)."""
    if items is None:
        return None
    if hasattr(items, "items"):
        items = items.items()
    out = []
    for item in items:
        region = None
        if isinstance(item, (list, tuple)) and len(item) == 2:
            vertex, position = item
        elif isinstance(item, (list, tuple)) and len(item) == 3:
            vertex, position, region = item
        elif rest_positions is not None and not isinstance(item, (list, tuple, dict, str)):
            vertex = item
            index = _plain(vertex) if hasattr(vertex, "tolist") else vertex
            if not isinstance(index, int) or isinstance(index, bool):
                raise ParameterError(f"a handle must be a vertex id, got {vertex!r}")
            if not 0 <= index < len(rest_positions):
                raise ParameterError(f"handle vertex {index} does not exist (the mesh has "
                                     f"{len(rest_positions)} vertices)")
            position = rest_positions[index]
        else:
            raise ParameterError("handles must be {vertex: (x, y, z)}, pairs (vertex, (x, y, z)),"
                                 f" triples (vertex, (x, y, z), region) or vertex ids; got {item!r}")
        out.append({"vertex": vertex, "position": position,
                    **({} if region is None else {"region": region})})
    return out

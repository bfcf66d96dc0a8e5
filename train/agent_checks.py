"""The checks :func:`rov_gym.train.agent_io.load_agent` makes before it builds anything.

An agent directory comes from someone else (the leaderboard loads the agents people
send), so every file is data to be checked, bounded and refused in one line
(:class:`AgentFormatError`, a ``ValueError``) before it costs memory or time:

- files: regular files only (a symlink, dangling or looping or not, a FIFO, a
  folder in a file's place are refused, never skipped), each under a size cap read
  from ``lstat`` before a byte is read (:data:`MAX_JSON_BYTES`, :data:`MAX_MODEL_BYTES`);
- JSON: UTF-8, nested at most :data:`MAX_JSON_DEPTH` deep (measured on the text before
  parsing, so no ``RecursionError``), finite numbers only (``NaN``, ``Infinity`` and
  ``1e400``, which Python reads as ``inf``, are refused);
- the declared policy: layer sizes and counts bounded and the parameter count of the
  policy it would build (:func:`policy_parameters`) at most
  :data:`MAX_POLICY_PARAMETERS`, before any policy is built;
- tensors: floating point and finite in float32, the dtype the policy uses, with the
  names and shapes of the policy the metadata declares (:func:`acting_tensor_shapes`,
  worked out without building it).

Nothing here needs torch: ``model.safetensors`` is read by the ``safetensors`` package
into numpy arrays, and only a ``model.pt`` (read with ``torch.load(...,
weights_only=True)``) or a policy that acts through torch (:func:`acts_through_torch`)
needs torch installed.
"""

from __future__ import annotations

import json
import math
import os
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.errors import one_line

#: The largest JSON file of an agent directory (bytes): observation spaces of 100,000
#: entries and their statistics fit in a few MiB.
MAX_JSON_BYTES = 16 * 1024 * 1024
#: The deepest nesting of lists and objects in an agent's JSON (the format needs 4).
MAX_JSON_DEPTH = 32
#: The most parameters a declared policy may have (whole policy, critics included).
MAX_POLICY_PARAMETERS = 16_000_000
#: The largest weight file (bytes): :data:`MAX_POLICY_PARAMETERS` float64 values and headers.
MAX_MODEL_BYTES = 8 * MAX_POLICY_PARAMETERS + (1 << 20)
#: Layers per network and units per layer a declared ``net_arch`` may have.
MAX_LAYERS, MAX_UNITS = 16, 4096
#: Critics a SAC or TD3 policy may declare.
MAX_CRITICS = 10
#: Activation functions a saved policy may name (torch.nn class names).
ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus")
#: Policy constructor arguments that matter for acting, with the JSON types they may have.
POLICY_KWARGS: dict[str, dict[str, tuple[type, ...]]] = {
    "ppo": {
        "net_arch": (list, dict),
        "activation_fn": (str,),
        "ortho_init": (bool,),
        "use_sde": (bool,),
        "log_std_init": (int, float),
        "full_std": (bool,),
        "use_expln": (bool,),
        "squash_output": (bool,),
        "share_features_extractor": (bool,),
    },
    "sac": {
        "net_arch": (list, dict),
        "activation_fn": (str,),
        "use_sde": (bool,),
        "log_std_init": (int, float),
        "use_expln": (bool,),
        "clip_mean": (int, float),
        "n_critics": (int,),
        "share_features_extractor": (bool,),
    },
    "td3": {
        "net_arch": (list, dict),
        "activation_fn": (str,),
        "n_critics": (int,),
        "share_features_extractor": (bool,),
    },
}
#: SB3's ``net_arch`` when a policy declares none.
_DEFAULT_ARCH = {"ppo": {"pi": [64, 64], "vf": [64, 64]}, "sac": [256, 256], "td3": [400, 300]}
#: Bounds of the numeric policy arguments.
_NUMERIC_BOUNDS = {"log_std_init": (-20.0, 2.0), "clip_mean": (1e-3, 1e3)}


class AgentFormatError(ValueError):
    """An agent directory is missing a file, or a file is malformed or inconsistent."""

    def __init__(self, *args: Any) -> None:  # always one line, whatever it quotes
        super().__init__(*(one_line(a) if isinstance(a, str) else a for a in args))


def fail(path: Path, problem: str) -> AgentFormatError:
    """The one-line error naming the file and what is wrong with it."""
    return AgentFormatError(f"{path}: {problem}")


# ----------------------------------------------------------------------------- files
def regular_file(path: Path, cap: int, *, required: bool = True) -> int | None:
    """The size of ``path`` if it is a regular file of at most ``cap`` bytes.

    ``None`` when it does not exist and ``required`` is False. A symlink (even to a good
    file), a FIFO, a device or a folder is refused: nothing is read through it.
    """
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        if required:
            raise fail(path, "file is missing") from None
        return None
    except OSError as e:
        raise fail(path, f"cannot be read ({e.strerror or e})") from None
    if stat.S_ISLNK(st.st_mode):
        raise fail(path, "is a symbolic link; an agent directory holds its own files, copy it in")
    if not stat.S_ISREG(st.st_mode):
        raise fail(path, "is not a regular file")
    if st.st_size > cap:
        raise fail(path, f"is {st.st_size} bytes, more than the {cap} allowed")
    return st.st_size


def looks_like_pickle(path: Path) -> bool:
    """Whether ``path`` starts as a pickle of protocol 2-5 does (PROTO, then the protocol)."""
    with open(path, "rb") as f:
        head = f.read(2)
    return len(head) == 2 and head[0] == 0x80 and 2 <= head[1] <= 5


#: Bytes :func:`json_depth` scans at a time (its memory beyond the text is a few times this).
DEPTH_CHUNK = 1 << 20


def json_depth(data: bytes, chunk: int = DEPTH_CHUNK) -> int:
    """The deepest nesting of ``[`` and ``{`` in the JSON text ``data`` (strings skipped).

    One pass over the bytes, ``chunk`` at a time, carrying what the scan knows from one
    chunk to the next (inside a string or not, an odd run of backslashes, the depth): time
    linear in the text, and memory the text plus a few times ``chunk``, for any content
    (a regular expression over a 16 MiB string once took 1.95 GB)."""
    arr = np.frombuffer(data, dtype=np.uint8)
    depth = deepest = 0
    inside = 0  # within a string at the chunk's start
    odd_run = 0  # the previous chunk ended in an odd run of backslashes
    for start in range(0, arr.size, chunk):
        c = arr[start : start + chunk]
        idx = np.arange(c.size, dtype=np.int32)
        last_other = np.maximum.accumulate(np.where(c == 92, np.int32(-1), idx))
        run = idx - last_other + np.where(last_other < 0, np.int32(odd_run), np.int32(0))
        before = np.empty_like(run)  # the run of backslashes just before each byte
        before[0] = odd_run
        before[1:] = run[:-1]
        quote = (c == 34) & (before % 2 == 0)  # a quote no backslash escapes
        in_string = (np.cumsum(quote, dtype=np.int32) + inside) % 2
        step = ((c == 91) | (c == 123)).astype(np.int32) - ((c == 93) | (c == 125))
        step[in_string == 1] = 0
        levels = np.cumsum(step, dtype=np.int64) + depth
        deepest = max(deepest, int(levels.max()))
        depth, inside, odd_run = int(levels[-1]), int(in_string[-1]), int(run[-1] % 2)
    return deepest


def read_json(path: Path) -> Any:
    """The JSON of ``path``, checked as the module docstring says."""
    regular_file(path, MAX_JSON_BYTES)
    if looks_like_pickle(path):
        raise fail(path, "is a pickle file where JSON data is expected; pickles are never loaded")
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise fail(path, f"is not UTF-8 text ({e})") from None
    depth = json_depth(data)
    if depth > MAX_JSON_DEPTH:
        raise fail(path, f"nests {depth} levels deep; at most {MAX_JSON_DEPTH} are allowed")

    def reject_constant(name: str) -> None:
        raise ValueError(f"non-finite number {name}")

    def finite_float(text: str) -> float:
        value = float(text)
        if not math.isfinite(value):
            raise ValueError(f"number {text} does not fit a float64")
        return value

    try:
        return json.loads(text, parse_constant=reject_constant, parse_float=finite_float)
    except (ValueError, RecursionError) as e:
        raise fail(path, f"is not valid JSON ({e})") from None


# ------------------------------------------------------------------------ JSON values
def require(path: Path, data: Mapping, key: str, types: tuple[type, ...]) -> Any:
    """``data[key]``, which must exist and have one of ``types`` (a bool only if named)."""
    if key not in data:
        raise fail(path, f"missing key {key!r}")
    value = data[key]
    names = "/".join(t.__name__ for t in types)
    if isinstance(value, bool) and bool not in types:
        raise fail(path, f"{key!r} must be {names}, got a bool")
    if not isinstance(value, types):
        raise fail(path, f"{key!r} must be {names}, got {type(value).__name__}")
    return value


def number(path: Path, data: Mapping, key: str, low: float, high: float) -> float:
    """``data[key]``, a number in ``[low, high]``."""
    value = require(path, data, key, (int, float))
    if not (math.isfinite(value) and low <= value <= high):
        raise fail(path, f"{key!r} must be a number in [{low:g}, {high:g}], got {value!r}")
    return float(value)


def finite_vector(path: Path, data: Mapping, key: str, n: int, low: Any = None,
                  high: Any = None, allowed: str = "") -> np.ndarray:  # fmt: skip
    """``data[key]``, a list of ``n`` finite numbers in ``[low, high]`` (entrywise;
    ``allowed`` says the range in words)."""
    value = require(path, data, key, (list,))
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise fail(path, f"{key!r} must be a list of numbers")
    arr = np.array(value, dtype=np.float64)
    if arr.shape != (n,):
        raise fail(path, f"{key!r} must have {n} entries, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise fail(path, f"{key!r} has non-finite values")
    bad = np.zeros(n, dtype=bool)
    if low is not None:
        bad |= arr < low
    if high is not None:
        bad |= arr > high
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise fail(path, f"{key!r}[{i}] = {arr[i]!r} is outside the range allowed: {allowed}")
    return arr


def parse_space(path: Path, data: Mapping, key: str) -> Any:
    """The ``Box`` recorded under ``key`` (``shape``, ``low``, ``high``), float32-finite."""
    from gymnasium import spaces

    spec = require(path, data, key, (dict,))
    shape = require(path, spec, "shape", (list,))
    if len(shape) != 1 or not isinstance(shape[0], int) or isinstance(shape[0], bool):
        raise fail(path, f"{key}.shape must be [n] with an integer n, got {shape}")
    if not 1 <= shape[0] <= 100_000:
        raise fail(path, f"{key}.shape must be [n] with 1 <= n <= 100000, got {shape}")
    n = shape[0]
    big = float(np.finfo(np.float32).max)
    low = finite_vector(path, spec, "low", n, -big, big, "finite in float32")
    high = finite_vector(path, spec, "high", n, -big, big, "finite in float32")
    if np.any(low > high):
        raise fail(path, f"{key}: low must not exceed high")
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), (n,), np.float32)


def check_normalization(path: Path, norm: Mapping, space: Any) -> None:
    """VecNormalize statistics that the observations in ``space`` can have produced.

    A mean of values inside ``[low, high]`` lies in it and their variance is at most
    ``(high - low)^2 / 4``; one more unit of variance allows for RunningMeanStd's prior
    (mean 0, variance 1). ``clip_obs`` in ``(0, 1e6]``, ``epsilon`` in ``[1e-12, 1]``.
    """
    n = space.shape[0]
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    slack = 1e-6 * np.maximum(1.0, np.abs(low) + np.abs(high))
    finite_vector(path, norm, "obs_mean", n, np.minimum(low, 0.0) - slack,
                  np.maximum(high, 0.0) + slack, "inside the observation space")  # fmt: skip
    finite_vector(
        path,
        norm,
        "obs_var",
        n,
        0.0,
        (high - low) ** 2 / 4.0 * (1 + 1e-6) + 1.0,
        "non-negative, at most (high - low)^2 / 4 + 1 of the observation space",
    )
    number(path, norm, "clip_obs", 1e-6, 1e6)
    number(path, norm, "epsilon", 1e-12, 1.0)


# --------------------------------------------------------------------------- policy
def check_net_arch(path: Path, net_arch: Any) -> dict[str, list[int]]:
    """The ``net_arch`` as ``{"pi": [...], "vf": [...], "qf": [...]}`` (a list is shared)."""

    def layers(v: Any, where: str) -> list[int]:
        if (
            not isinstance(v, list)
            or len(v) > MAX_LAYERS
            or not all(
                isinstance(x, int) and not isinstance(x, bool) and 1 <= x <= MAX_UNITS for x in v
            )
        ):
            raise fail(
                path,
                f"{where} must be a list of at most {MAX_LAYERS} layer sizes in "
                f"[1, {MAX_UNITS}], got {v!r}",
            )
        return list(v)

    if isinstance(net_arch, dict):
        unknown = sorted(set(net_arch) - {"pi", "vf", "qf"}, key=str)
        if unknown:
            raise fail(path, f"net_arch has unknown keys {unknown} (allowed: pi, vf, qf)")
        return {k: layers(v, f"net_arch[{k!r}]") for k, v in net_arch.items()}
    shared = layers(net_arch, "net_arch")
    return {"pi": shared, "vf": shared, "qf": shared}


def _mlp(n_in: int, sizes: list[int], n_out: int) -> int:
    total, width = 0, n_in
    for size in [*sizes, n_out]:
        total += (width + 1) * size
        width = size
    return total


def policy_parameters(algo: str, n_obs: int, n_act: int, kwargs: Mapping) -> int:
    """About how many parameters the SB3 policy of these settings holds (an upper bound:
    every network with its output layer, the critics ``n_critics`` times, SAC and TD3
    with their target copies)."""
    nets = check_net_arch(Path("policy_kwargs"), kwargs.get("net_arch", _DEFAULT_ARCH[algo]))
    pi, vf, qf = nets.get("pi", []), nets.get("vf", []), nets.get("qf", [])
    if algo == "ppo":
        return _mlp(n_obs, pi, 2 * n_act) + _mlp(n_obs, vf, 1)
    critics = int(kwargs.get("n_critics", 2))
    actor = _mlp(n_obs, pi, 2 * n_act)
    return 2 * (actor + critics * _mlp(n_obs + n_act, qf, 1))


def policy_kwargs(path: Path, algo: str, raw: Mapping, n_obs: int, n_act: int) -> dict:
    """The policy constructor arguments of ``raw``, checked and bounded (module docstring),
    as JSON values (``activation_fn`` a torch.nn class name)."""
    allowed = POLICY_KWARGS[algo]
    unknown = sorted(set(raw) - set(allowed), key=str)
    if unknown:
        raise fail(
            path,
            f"policy_kwargs has unknown keys {unknown} (allowed for {algo}: {sorted(allowed)})",
        )
    kwargs = {}
    for key, value in raw.items():
        require(path, raw, key, allowed[key])
        if key in _NUMERIC_BOUNDS:
            number(path, raw, key, *_NUMERIC_BOUNDS[key])
        if key == "n_critics" and not 1 <= value <= MAX_CRITICS:
            raise fail(path, f"policy_kwargs.n_critics must lie in [1, {MAX_CRITICS}], got {value}")
        if key == "net_arch":
            check_net_arch(path, value)
            missing = [k for k in ("pi", "qf") if k not in value]
            if algo != "ppo" and isinstance(value, dict) and missing:
                raise fail(
                    path,
                    f"net_arch of {algo} as a mapping needs both 'pi' (the actor) and 'qf' "
                    f"(the critics); {missing[0]!r} is missing",
                )
        if key == "activation_fn" and value not in ACTIVATIONS:
            raise fail(
                path, f"activation_fn {value!r} is not one of the allowed {list(ACTIVATIONS)}"
            )
        kwargs[key] = value
    count = policy_parameters(algo, n_obs, n_act, raw)
    if count > MAX_POLICY_PARAMETERS:
        raise fail(
            path,
            f"the declared policy would hold about {count:,} parameters, more than the "
            f"{MAX_POLICY_PARAMETERS:,} allowed; it was not built",
        )
    return kwargs


def acts_through_torch(algo: str, kwargs: Mapping) -> bool:
    """Whether the policy of these (checked) settings acts only through torch: a PPO with
    a tanh-squashed gSDE, a SAC with gSDE (its mean clipped by a Hardtanh). Every other
    policy's deterministic action is :mod:`rov_gym.train.inference`'s float64 path."""
    if algo == "ppo":
        return bool(kwargs.get("squash_output", False))
    return algo == "sac" and bool(kwargs.get("use_sde", False))


def actor_hidden(algo: str, kwargs: Mapping) -> list[int]:
    """The actor's hidden layer sizes of these (checked) settings, as SB3 reads
    ``net_arch``: a list is every network's, a mapping gives the actor ``pi``."""
    net_arch = kwargs.get("net_arch", _DEFAULT_ARCH[algo])
    return list(net_arch.get("pi", []) if isinstance(net_arch, dict) else net_arch)


def acting_tensor_shapes(
    algo: str, n_obs: int, n_act: int, kwargs: Mapping
) -> dict[str, tuple[int, ...]]:
    """The names and shapes of the tensors a policy of these (checked) settings acts with,
    as :func:`rov_gym.train.agent_io.save_agent` writes them (PPO: the whole actor-critic
    policy; SAC and TD3: the actor), worked out without building the policy.

    Only for a policy outside :func:`acts_through_torch`; ``tests/test_inference.py``
    compares them with the ``state_dict`` of the policies SB3 builds.
    """
    from rov_gym.train.inference import DEFAULT_ACTIVATION, actor_layers

    activation = kwargs.get("activation_fn", DEFAULT_ACTIVATION[algo])
    hidden = actor_hidden(algo, kwargs)
    shapes: dict[str, tuple[int, ...]] = {}
    for name, shape, _ in actor_layers(algo, n_obs, n_act, hidden, activation):
        shapes[f"{name}.weight"], shapes[f"{name}.bias"] = shape, shape[:1]
    last_pi = hidden[-1] if hidden else n_obs
    if algo == "ppo":
        net_arch = kwargs.get("net_arch", _DEFAULT_ARCH[algo])
        vf = list(net_arch.get("vf", []) if isinstance(net_arch, dict) else net_arch)
        sizes = [n_obs, *vf]
        for k in range(len(vf)):
            shapes[f"mlp_extractor.value_net.{2 * k}.weight"] = (sizes[k + 1], sizes[k])
            shapes[f"mlp_extractor.value_net.{2 * k}.bias"] = (sizes[k + 1],)
        shapes["value_net.weight"], shapes["value_net.bias"] = (1, sizes[-1]), (1,)
        if kwargs.get("use_sde", False):  # gSDE's exploration matrix, per latent unit
            shapes["log_std"] = (last_pi, n_act if kwargs.get("full_std", True) else 1)
        else:
            shapes["log_std"] = (n_act,)
    elif algo == "sac":
        shapes["actor.log_std.weight"], shapes["actor.log_std.bias"] = (n_act, last_pi), (n_act,)
    return shapes


#: The safetensors dtypes a weight may have (every float one numpy reads), read as float32.
FLOAT_DTYPES = {"F16": np.float16, "F32": np.float32, "F64": np.float64, "BF16": None}
#: The other safetensors dtypes numpy reads (refused as weights by :func:`check_tensors`).
_OTHER_DTYPES = {"I8": np.int8, "I16": np.int16, "I32": np.int32, "I64": np.int64,
                 "U8": np.uint8, "U16": np.uint16, "U32": np.uint32, "U64": np.uint64,
                 "BOOL": np.bool_, "C64": np.complex64}  # fmt: skip


def _safetensors_array(path: Path, name: str, dtype: str, shape: list, data: bytes) -> np.ndarray:
    """One tensor of a safetensors file as a numpy array (little-endian, as the format is)."""
    if dtype == "BF16":  # the upper half of a float32: widened exactly
        raw = np.frombuffer(data, dtype="<u2").astype(np.uint32) << np.uint32(16)
        return raw.view(np.float32).reshape(shape)
    kind = FLOAT_DTYPES.get(dtype) or _OTHER_DTYPES.get(dtype)
    if kind is None:
        raise fail(
            path,
            f"tensor {name!r} has dtype {dtype}; weights must be one of {sorted(FLOAT_DTYPES)}",
        )
    return np.frombuffer(data, dtype=np.dtype(kind).newbyteorder("<")).reshape(shape)


def read_tensors(directory: Path, model_file: str, torch_file: str) -> tuple[Path, dict]:
    """The named tensors of ``model_file`` (safetensors, read without torch) or
    ``torch_file`` (read with ``torch.load(..., weights_only=True)``; it needs torch) as
    numpy arrays, each file size-capped before it is read. A floating tensor of
    ``torch_file`` comes as float32 (the dtype :func:`check_tensors` makes of it)."""
    st, pt = directory / model_file, directory / torch_file
    if regular_file(st, MAX_MODEL_BYTES, required=False) is not None:
        from safetensors import SafetensorError, deserialize

        if looks_like_pickle(st):
            raise fail(st, "is a pickle file where safetensors data is expected")
        try:
            entries = deserialize(st.read_bytes())
        except (SafetensorError, ValueError, RuntimeError, OSError) as e:
            raise fail(st, f"is not a valid safetensors file ({e})") from None
        return st, {
            name: _safetensors_array(st, name, v["dtype"], v["shape"], v["data"])
            for name, v in entries
        }
    if regular_file(pt, MAX_MODEL_BYTES, required=False) is not None:
        try:
            import torch
        except ImportError:
            raise fail(
                pt,
                "is read with torch, which is not installed: pip install 'rov-gym[train]', "
                f"or re-export the agent with save_agent ({model_file})",
            ) from None
        try:
            data = torch.load(pt, map_location="cpu", weights_only=True)
        except Exception as e:  # torch raises UnpicklingError, RuntimeError, EOFError, ...
            # torch's own message advises weights_only=False, which would run the file's code:
            # it is not passed on
            raise fail(
                pt,
                f"cannot be read as plain tensors ({type(e).__name__}); it was refused without "
                "running anything in it. Re-export the agent with save_agent (safetensors)",
            ) from None
        if not isinstance(data, dict) or not all(
            isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in data.items()
        ):
            raise fail(pt, "must hold a dict of named tensors")
        out = {}
        for key, t in data.items():
            t = t.detach().to("cpu")
            try:
                out[key] = (t.to(torch.float32) if t.is_floating_point() else t).numpy()
            except (TypeError, RuntimeError):  # a dtype numpy lacks (quantized, ...)
                raise fail(pt, f"tensor {key!r} must be floating point, got {t.dtype}") from None
        return pt, out
    raise fail(st, f"file is missing (nor is there a {torch_file})")


def check_tensors(
    path: Path, tensors: Mapping[str, np.ndarray], expected: Mapping[str, tuple[int, ...]]
) -> dict[str, np.ndarray]:
    """``tensors`` as float32 arrays, with the names and shapes of ``expected`` and finite
    *as float32* (a float64 1e300 is finite in float64 and inf once the policy holds it)."""
    missing = sorted(set(expected) - set(tensors))
    extra = sorted(set(tensors) - set(expected))
    if missing or extra:
        raise fail(
            path, f"tensor names do not match the policy: missing {missing}, unexpected {extra}"
        )
    out = {}
    for key, shape in expected.items():
        t = tensors[key]
        if tuple(t.shape) != tuple(shape):
            raise fail(path, f"tensor {key!r} has shape {tuple(t.shape)}, expected {tuple(shape)}")
        if t.dtype.kind != "f":
            raise fail(path, f"tensor {key!r} must be floating point, got {t.dtype}")
        with np.errstate(over="ignore"):  # a float64 beyond float32's range becomes inf
            used = np.ascontiguousarray(t, dtype=np.float32)
        if not bool(np.isfinite(used).all()):
            raise fail(path, f"tensor {key!r} has non-finite values in float32")
        out[key] = used
    return out

"""Plug-in emission: a self-contained Python module (numpy and math only) for a `Reward`.

Safe by construction: the module is built as a Python `ast` and printed with `ast.unparse`.
Spec text never becomes code: signals are addressed by column index, numbers are float
literals (infinities as `math.inf`), names in the spec appear only inside string constants.
The constants are the fields of the reward's header (compiler.header), upper case. The fixed
parts are stlc's own `kernels` and `runtime` modules, embedded from their source.
The emitted source is compiled as a self-check before it is returned, and it ends with a
checksum of everything above it, which `load_plugin` verifies.
"""

from __future__ import annotations

import ast
import hashlib
import inspect
import math
from typing import Any

from stlc._version import __version__
from stlc.compiler import runtime
from stlc.compiler.header import RewardHeader, constants
from stlc.compiler.normalize import BOUNDS_HINT
from stlc.errors import PluginError
from stlc.semantics import kernels
from stlc.syntax import ast as A

PLUGIN_VERSION = 1
HEADER = "stlc reward plug-in"

_INTERFACE = '''
def reward_batch(windows):
    """Step rewards of windows shaped (n, TAU, len(SIGNALS)), newest sample last."""
    w = check_windows(windows, TAU, len(SIGNALS))
    x = argument_values(_phi, w, PROBLEM, TAU, HRZ_INNER, DELTA)
    return step_rewards(x, PROBLEM, OUTER, BETA, RHO_LOW, RHO_HIGH, OFFSET)


def rb_batch(windows):
    """Definition 4 of the paper: 1 if phi holds for every delay d = 0..DELTA, else 0."""
    return rb_values(_phi, check_windows(windows, TAU, len(SIGNALS)), TAU, HRZ_INNER, DELTA)


def rho_delayed_batch(windows):
    """min over d = 0..DELTA of rho(phi) on the window ending d samples before the newest."""
    w = check_windows(windows, TAU, len(SIGNALS))
    return rho_delayed_values(_phi, w, TAU, HRZ_INNER, DELTA)


def _single(window):
    w = np.asarray(window, dtype=np.float64)
    if w.ndim != 2:
        raise ValueError(f"a single window has 2 axes (TAU, len(SIGNALS)), got shape {w.shape}")
    return w[None]


def reward(window):
    """The step reward of one window shaped (TAU, len(SIGNALS))."""
    return float(reward_batch(_single(window))[0])


def rb(window):
    return int(rb_batch(_single(window))[0])


def rho_delayed(window):
    return float(rho_delayed_batch(_single(window))[0])
'''


#: The numpy function of each spec function.
_FUNCTIONS = {"abs": "abs", "min": "minimum", "max": "maximum"}


def _literal(value: Any) -> ast.expr:
    if isinstance(value, bool) or value is None:
        return ast.Constant(value)
    if isinstance(value, float) and math.isinf(value):
        inf = ast.Attribute(ast.Name("math", ast.Load()), "inf", ast.Load())
        return inf if value > 0 else ast.UnaryOp(ast.USub(), inf)
    if isinstance(value, float) and math.isnan(value):
        raise PluginError("cannot emit NaN")
    if isinstance(value, int | float | str):
        return ast.Constant(value)
    if isinstance(value, tuple):
        return ast.Tuple([_literal(v) for v in value], ast.Load())
    raise PluginError(f"cannot emit a constant of type {type(value).__name__}")


def _call(func: str, *args: ast.expr, attr: str | None = None) -> ast.expr:
    target: ast.expr = ast.Name(func, ast.Load())
    if attr is not None:
        target = ast.Attribute(target, attr, ast.Load())
    return ast.Call(target, list(args), [])


def _name(n: str) -> ast.expr:
    return ast.Name(n, ast.Load())


class _FormulaCode:
    """Straight-line code for phi: one assignment per distinct sub-formula, post-order."""

    def __init__(self, signals: tuple[str, ...]) -> None:
        self.column = {name: j for j, name in enumerate(signals)}
        self.body: list[ast.stmt] = []
        self.memo: dict[A.Formula, str] = {}

    def var(self, name: str) -> ast.expr:
        return ast.Subscript(_name("c"), ast.Constant(self.column[name]), ast.Load())

    def expr(self, e: A.Expr) -> ast.expr:
        match e:
            case A.Num(value=v):
                return ast.Constant(float(v))
            case A.Var(name=n):
                return self.var(n)
            case A.Neg(arg=a):
                return ast.UnaryOp(ast.USub(), self.expr(a))
            case A.BinOp(op=op, left=l, right=r):
                ops = {"+": ast.Add(), "-": ast.Sub(), "*": ast.Mult(), "/": ast.Div()}
                return ast.BinOp(self.expr(l), ops[op], self.expr(r))
            case A.Call(func=func, args=args):
                numpy_name = _FUNCTIONS[func]  # a fixed name: the spec's text never is code
                return _call("np", *(self.expr(a) for a in args), attr=numpy_name)
        raise PluginError(f"cannot emit expression {e!r}")

    def formula(self, phi: A.Formula) -> str:
        if phi in self.memo:
            return self.memo[phi]
        value = self.node(phi)
        name = f"_v{len(self.memo)}"
        self.body.append(ast.Assign([ast.Name(name, ast.Store())], value))
        self.memo[phi] = name
        return name

    def node(self, phi: A.Formula) -> ast.expr:
        f, boolean = self.formula, _name("boolean")
        match phi:
            case A.Const(value=v):
                return _call(
                    "np", _name("shape"), _literal(math.inf if v else -math.inf), attr="full"
                )
            case A.Atom(name=n):
                return _call("atom", self.var(n), boolean)
            case A.Compare(terms=terms, ops=ops):
                values = ast.List([self.expr(t) for t in terms], ast.Load())
                return _call("compare", values, _literal(tuple(ops)), boolean, _name("shape"))
            case A.Not(arg=a):
                return ast.UnaryOp(ast.USub(), _name(f(a)))
            case A.And() | A.Or():  # a chain, folded left to right into one accumulator
                fold = "minimum" if isinstance(phi, A.And) else "maximum"
                first, *rest = A.operands(phi)
                acc = f"_c{len(self.body)}"
                value: ast.expr = _name(f(first))
                for operand in rest:
                    step = _call("np", value, _name(f(operand)), attr=fold)
                    self.body.append(ast.Assign([ast.Name(acc, ast.Store())], step))
                    value = _name(acc)
                return value
            case A.Implies(left=l, right=r):
                return _call(
                    "np", ast.UnaryOp(ast.USub(), _name(f(l))), _name(f(r)), attr="maximum"
                )
            case A.Iff(left=l, right=r):
                return _call("iff", _name(f(l)), _name(f(r)))
            case A.Eventually(interval=i, arg=a):
                return _call("window_max", _name(f(a)), ast.Constant(i.start), ast.Constant(i.end))
            case A.Always(interval=i, arg=a):
                return _call("window_min", _name(f(a)), ast.Constant(i.start), ast.Constant(i.end))
            case A.Until(interval=i, left=l, right=r):
                args = (_name(f(l)), _name(f(r)), ast.Constant(i.start), ast.Constant(i.end))
                return _call("until", *args)
            case A.Once(interval=i, arg=a) | A.Historically(interval=i, arg=a):
                kind = "once" if isinstance(phi, A.Once) else "historically"
                if i is None:
                    return _call(f"{kind}_all", _name(f(a)))
                window = (ast.Constant(i.start), ast.Constant(i.end))
                return _call(f"{kind}_window", _name(f(a)), *window)
            case A.Since(interval=i, left=l, right=r):
                if i is None:
                    return _call("since_all", _name(f(l)), _name(f(r)))
                args = (_name(f(l)), _name(f(r)), ast.Constant(i.start), ast.Constant(i.end))
                return _call("since", *args)
        raise PluginError(f"cannot emit formula {phi!r}")


def _phi_function(reward: RewardHeader) -> ast.FunctionDef:
    code = _FormulaCode(reward.signals)
    result = code.formula(reward.inner)
    body = [*code.body, ast.Return(_name(result))]
    args = ast.arguments(
        posonlyargs=[],
        args=[ast.arg(n) for n in ("c", "shape", "boolean")],
        vararg=None,
        kwonlyargs=[],
        kw_defaults=[],
        kwarg=None,
        defaults=[],
    )
    return ast.FunctionDef(name="_phi", args=args, body=body, decorator_list=[], returns=None)


def _module_body(module: Any) -> list[ast.stmt]:
    """A module's statements without its docstring and imports."""
    tree = ast.parse(inspect.getsource(module))
    body = tree.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]
    return [s for s in body if not isinstance(s, ast.Import | ast.ImportFrom)]


def _docstring(reward: RewardHeader) -> str:
    return (
        f"{HEADER} v{PLUGIN_VERSION}: Problem {reward.problem} for {reward.name!r} "
        f"(generated by stlc {__version__}; do not edit).\n\n"
        "Needs numpy only. A window is an array of shape (TAU, len(SIGNALS)), newest sample\n"
        "last; at the start of an episode pad it with the initial sample. Functions:\n"
        "reward(window), reward_batch(windows), rb(window), rb_batch(windows),\n"
        "rho_delayed(window), rho_delayed_batch(windows).\n"
    )


def emit_plugin(reward: RewardHeader) -> str:
    """The plug-in module source for `reward` (deterministic: same reward, same text).

    A reward that can return +-inf is refused unless it asks for the raw rewards
    (normalization 'none')."""
    low, high = reward.reward_range()
    if reward.normalization != "none" and not (math.isfinite(low) and math.isfinite(high)):
        raise PluginError(
            f"refusing to emit a plug-in for '{reward.name}' that can return +-inf: its "
            f"Problem {reward.problem} rewards span [{low:g}, {high:g}] with normalization "
            f"{reward.normalization!r}",
            hint=f"{BOUNDS_HINT}, or ask for the raw rewards with --normalize none",
        )
    values = {"STLC_PLUGIN_VERSION": PLUGIN_VERSION, "STLC_VERSION": __version__}
    values.update(constants(reward))
    body: list[ast.stmt] = [
        ast.Expr(ast.Constant(_docstring(reward))),
        ast.Import([ast.alias("math")]),
        ast.Import([ast.alias("numpy", "np")]),
        ast.ImportFrom("numpy.typing", [ast.alias("NDArray")], 0),
        ast.ImportFrom("collections.abc", [ast.alias("Callable")], 0),
        ast.ImportFrom("typing", [ast.alias("Any")], 0),
    ]
    body += [ast.Assign([ast.Name(k, ast.Store())], _literal(v)) for k, v in values.items()]
    body += _module_body(kernels) + _module_body(runtime)
    body.append(_phi_function(reward))
    body += ast.parse(_INTERFACE).body
    tree = ast.fix_missing_locations(ast.Module(body, []))
    source = ast.unparse(tree) + "\n"
    try:
        compile(source, "<stlc plug-in>", "exec")
    except SyntaxError as exc:  # a bug in the emitter, never in the user's spec
        raise PluginError(f"internal error: the emitted plug-in does not compile: {exc}") from None
    return source + f"CHECKSUM = {checksum(source)!r}\n"


def checksum(source: str) -> str:
    return "sha256:" + hashlib.sha256(source.encode("utf-8")).hexdigest()

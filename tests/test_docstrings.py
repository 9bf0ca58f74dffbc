"""Every public name has a docstring that documents every parameter (python-control has such
a test).

**Public names** are the names in ``gaitsym.__all__`` and in the ``__all__`` of every
sub-package of :mod:`gaitsym` that defines one (found by walking the package, so a
sub-package that gains an ``__all__`` is covered at once). Of those, functions and classes
are checked; constants and modules are not.

**Which parameters.** A function: every parameter of its signature except ``self`` and
``cls``; ``*args`` and ``**kwargs`` count too (documented as ``args``/``kwargs``, with or
without the stars). A class: its constructor's parameters, i.e. the signature of the class
(for a dataclass, its ``init`` fields; for an exception or any other class, its
``__init__``'s). Methods other than the constructor are not checked, nor are
``typing.Protocol`` classes (they describe what other classes provide and are never
constructed).

**Documented** means the docstring names the parameter the way the docstrings here do: a
reST literal that starts with the name (````name````, ````name=3````, ````name.attr````), a
numpy-style definition line (``name : type`` or ``a, name : type`` at the start of a line, or
``name`` or ``a, name`` alone on a line with a more indented description below it) or a reST field
(``:param name:``). A bare word does not count (``study`` in prose is not ````study````).
For a class the docstring is the class's and its own ``__init__``'s together; a dataclass
field or a ``NamedTuple`` field is documented also by an attribute docstring (a string
literal right below the field in the class body of the class or a base class).
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re
import textwrap
from collections.abc import Callable
from typing import NamedTuple, Protocol

import pytest

from tests.public_api import public_packages

PACKAGES = public_packages()


def public_callables(package: str) -> list[tuple[str, object]]:
    """The functions and classes a package lists in ``__all__``."""
    module = importlib.import_module(package)
    return [
        (name, obj)
        for name in module.__all__
        if inspect.isclass(obj := getattr(module, name)) or inspect.isfunction(obj)
    ]


def _attribute_docs(cls: type) -> set[str]:
    """Fields of ``cls`` and its bases with an attribute docstring below them."""
    names: set[str] = set()
    for klass in cls.__mro__:
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        except (OSError, TypeError, SyntaxError):
            continue
        if not tree.body or not isinstance(tree.body[0], ast.ClassDef):
            continue
        body = tree.body[0].body
        for this, following in zip(body, body[1:]):
            if (
                isinstance(this, ast.AnnAssign)
                and isinstance(this.target, ast.Name)
                and isinstance(following, ast.Expr)
                and isinstance(following.value, ast.Constant)
                and isinstance(following.value.value, str)
            ):
                names.add(this.target.id)
    return names


def names_parameter(doc: str, name: str) -> bool:
    """Whether ``doc`` documents ``name`` by the rule in this module's docstring."""
    n = re.escape(name)
    return bool(
        re.search(rf"``\*{{0,2}}{n}(?![A-Za-z0-9_])", doc)
        or re.search(rf"^\s*([\w*]+\s*,\s*)*\*{{0,2}}{n}\s*(,\s*[\w*]+\s*)*:(?!:)", doc, re.M)
        or re.search(rf":param\s+(\S+\s+)?\*{{0,2}}{n}:", doc)
        or re.search(
            rf"^([ \t]*)([\w*]+[ \t]*,[ \t]*)*\*{{0,2}}{n}([ \t]*,[ \t]*[\w*]+)*[ \t]*\n\1[ \t]+\S",
            doc,
            re.M,
        )
    )


def _parameters(fn: Callable[..., object] | type) -> list[str]:
    try:
        signature = inspect.signature(fn)
    except (TypeError, ValueError):
        return []
    return [p for p in signature.parameters if p not in ("self", "cls")]


def _own_doc(obj: object) -> str | None:
    """The docstring written on ``obj`` itself: not a base class's, not the signature
    :mod:`dataclasses` puts on a class that has none."""
    doc = vars(obj).get("__doc__") if inspect.isclass(obj) else getattr(obj, "__doc__", None)
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj) and doc is not None:
        generated = obj.__name__ + str(inspect.signature(obj)).replace(" -> None", "")
        if doc == generated:
            return None
    return doc or None


def undocumented(obj: object) -> list[str]:
    """The parameters of the function or class ``obj`` its docstring does not document;
    ``["(no docstring)"]`` when it has none."""
    if not _own_doc(obj):
        return ["(no docstring)"]
    documented: set[str] = set()
    if inspect.isclass(obj):
        # the class's docstring, and the docstrings of the class whose __init__ it runs
        home = next((k for k in obj.__mro__ if "__init__" in vars(k)), object)
        doc = "\n".join(
            filter(None, (_own_doc(obj), _own_doc(home), vars(home)["__init__"].__doc__))
        )
        if getattr(obj, "_is_protocol", False):
            return []  # a typing.Protocol says what others provide; it is never constructed
        if dataclasses.is_dataclass(obj):
            params = [f.name for f in dataclasses.fields(obj) if f.init]
            documented = _attribute_docs(obj)
        else:
            params = _parameters(obj)
            if issubclass(obj, tuple) and hasattr(obj, "_fields"):  # a NamedTuple's fields
                documented = _attribute_docs(obj)
    else:
        doc = obj.__doc__ or ""
        params = _parameters(obj)  # type: ignore[arg-type]
    doc = inspect.cleandoc(doc)
    return [p for p in params if p not in documented and not names_parameter(doc, p)]


def test_the_walk_finds_the_sub_packages():
    # the packages that re-export their names today; a new one joins without a change here
    assert {"gaitsym", "gaitsym.replay", "gaitsym.logs", "gaitsym.analysis.stats"} <= set(PACKAGES)


def test_the_rule_accepts_the_documented_forms_and_rejects_prose():
    def f(study, jobs, n_s, out, where, *args, **kwargs):  # pragma: no cover - never called
        """Analyse every ``study.subjects`` in ``jobs=2`` workers.

        n_s : int
            strides.
        jobs, out
            the workers and the folder.
        :param where: the place.
        ``*args`` and ``kwargs`` go on.
        """

    assert undocumented(f) == []

    def k(out):  # pragma: no cover
        """Writes to
        out
        and returns."""

    assert undocumented(k) == ["out"]  # a word alone on a line, nothing indented below it

    def g(study, jobs):  # pragma: no cover
        """The study, in jobs (``jobsite``)."""

    assert undocumented(g) == ["study", "jobs"]

    def h(x):  # pragma: no cover
        pass

    assert undocumented(h) == ["(no docstring)"]


def test_dataclass_fields_are_documented_by_the_class_or_an_attribute_docstring():
    @dataclasses.dataclass
    class Point:
        """A point at ``x``."""

        x: float
        y: float
        """Height, m."""
        z: float = 0.0
        tag: str = dataclasses.field(default="", init=False)

    assert undocumented(Point) == ["z"]


def test_namedtuple_fields_count_attribute_docstrings_and_protocols_are_not_checked():
    class Sample(NamedTuple):
        """One sample at ``t``."""

        t: int
        x: float
        """Angle, rad."""
        y: float

    class Source(Protocol):
        """Whatever can ``read``."""

        def read(self) -> float: ...  # pragma: no cover

    assert undocumented(Sample) == ["y"]
    assert undocumented(Source) == []


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_documents_every_parameter(package):
    missing = {}
    for name, obj in public_callables(package):
        params = undocumented(obj)
        if params:
            missing[name] = params
    assert not missing, f"{package}: undocumented parameters {missing}"

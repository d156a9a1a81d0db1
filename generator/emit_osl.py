"""Writes the OSL of the Cellular Noise node: templates in osl/src/, data from the generator.

The shader's functions are OSL in ``osl/src/*.osl.j2`` (Jinja2 templates: per dimension
d they loop over the axes x, y, z, w of d, so each dimension gets small, fully scalar
functions: no array is indexed by a run-time value in the hot loop, Cycles range-checks
such accesses, except the order table itself). This module renders them and writes what
is data: the hashes (from ``hashes``, the same statement text the reference executes),
the tables (from ``tables``), the vocabulary's constants and shader parameters
(``addon/vocabulary.py``). It assembles one self-contained shader per variant
(``addon/shader_variants.py``; a Text datablock cannot include another file): it
includes only stdosl.h.

Arithmetic is cell-local, as in Blender's Voronoi: a point's offset from the query is
(integer cell difference) + (position in the cell) - (query's position in its cell), so
it stays exact however far the query is from the origin.

Dimension, feature, metric, grid and traversal are shader parameters: when they are
constants (unconnected, or constant-folded Menu Switches), OSL's runtime optimizer
removes the branches that are not taken, so one file serves every setting.
"""
from __future__ import annotations

import itertools
import math
import re
import textwrap
from pathlib import Path

import jinja2

from . import hashes, metrics
from addon import shader_variants
from addon import vocabulary as vocab
from addon.shader_variants import FULL, ShaderVariant
from addon.vocabulary import COORD_LIMIT

from .tables import DIMENSIONS, tables

SOURCE_DIR = Path(__file__).resolve().parent.parent / "osl" / "src"
LINE_WIDTH = 100  # of the emitted shaders

SHADER_NAME = FULL.shader
OSL_FILE = FULL.file

AXES = "xyzw"
OFFSET_BITS = 3  # each canonical offset coordinate + 2, in 3 bits
NEIGHBOR_ID_SHIFT = 12  # 10 bits of neighbor id (608 < 1024)
PRIMARY_BIT = 22        # set on primary neighbors: the loop tests their threshold
STACK_BITS = 5          # the descent's next-child index per level (0 .. 2^d) in 5 bits
# Dimensions whose shader holds the optimal order of every region (2D 8 x 20, 3D 48 x 116
# entries): no symmetry decode per visit. 4D (384 x 608) maps the canonical row instead.
REGION_TABLE_DIMENSIONS = (1, 2, 3)


def _shifted(expr: str, bits: int, left: bool = False) -> str:
    """(expr >> bits), or expr alone for 0 bits."""
    return f"({expr} {'<<' if left else '>>'} {bits})" if bits else expr


def _weighted(terms: list[tuple[str, int]]) -> str:
    """a + 2 * b + ...: a sum of terms times constant weights."""
    return " + ".join(name if weight == 1 else f"{weight} * {name}" for name, weight in terms)


def _nested(fn: str, items: list[str]) -> str:
    """fn(fn(a, b), c) ...: OSL's min/max take two arguments."""
    expr = items[0]
    for item in items[1:]:
        expr = f"{fn}({expr}, {item})"
    return expr


def _rows(items: list[str], indent: str) -> str:
    """items, comma-separated, filled into lines of at most LINE_WIDTH characters."""
    lines, line = [], ""
    for item in items:
        if line and len(indent) + len(line) + len(item) + 3 > LINE_WIDTH:  # ", " and ","
            lines.append(line + ",")
            line = ""
        line += (", " if line else "") + item
    return "\n".join(indent + row for row in lines + [line])


def _table(kind: str, name: str, values) -> str:
    """A table as an accessor function: OSL has no global variables, and a local array
    initialised from constants is folded into a constant by OSL's optimizer."""
    text = [str(int(v)) if kind == "int" else f"{float(v):.1f}" for v in values]
    return (f"{kind} {name}(int i)\n{{\n    {kind} table[{len(text)}] = {{\n"
            f"{_rows(text, '        ')}\n    }};\n    return table[i];\n}}\n")


def _local_table(name: str, values) -> str:
    """A local int array initialised from constants (folded by OSL's optimizer)."""
    text = [str(int(v)) for v in values]
    return f"    int {name}[{len(text)}] = {{\n{_rows(text, '        ')}\n    }};"


def _pack_offset(offset) -> int:
    packed = 0
    for k, o in enumerate(offset):
        packed |= (int(o) + 2) << (OFFSET_BITS * k)
    return packed


def _pack_children(order) -> list[int]:
    """Child ids in visiting order, 4 bits each, 8 per int."""
    words = []
    for start in range(0, len(order), 8):
        word = 0
        for j, c in enumerate(order[start:start + 8]):
            word |= int(c) << (4 * j)
        words.append(word - (1 << 32) if word >= 1 << 31 else word)
    return words


# --------------------------------------------------------------------------------------
# templates

ENVIRONMENT = jinja2.Environment(
    loader=jinja2.FileSystemLoader(SOURCE_DIR), undefined=jinja2.StrictUndefined,
    trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True, autoescape=False)


def _render(template: str, **context) -> str:
    return ENVIRONMENT.get_template(template).render(**context)


def _source_files() -> list[str]:
    """The templates' names (sorted: the output is deterministic)."""
    return [p.name[:-len(".osl.j2")] for p in sorted(SOURCE_DIR.glob("*.osl.j2"))]


def _dimension_context(d: int, core: bool = False, uniform: bool = False) -> dict:
    """What the templates of dimension d use: its axes, what varies per dimension, and
    helpers that write a comma-separated or operator-joined list over the axes (a
    format's {a} is the axis name)."""
    axes = AXES[:d]

    def each(fmt: str, sep: str = ", ") -> str:
        return sep.join(fmt.replace("{a}", a) for a in axes)

    def position_outputs(name: str) -> str:
        """position and position_w of a point (1D: on W, Position (0, 0, 0), as Blender's)."""
        if d == 1:
            return f"position = point(0.0, 0.0, 0.0);\n    position_w = {name}_x;"
        xyz = [f"{name}_{a}" for a in AXES[:min(d, 3)]] + ["0.0"] * (3 - min(d, 3))
        return (f"position = point({', '.join(xyz)});\n"
                f"    position_w = {name + '_w' if d == 4 else '0.0'};")

    return dict(
        d=d, axes=axes, core=core, uniform=uniform,
        region_table=d in REGION_TABLE_DIMENSIONS,
        offset_bits=OFFSET_BITS, stack_bits=STACK_BITS, stack_mask=(1 << STACK_BITS) - 1,
        n_children=1 << d, child_words=_child_words(d),
        each=each,
        names=lambda prefix: each(prefix + "{a}"),
        params=lambda osl_type, prefix: each(f"{osl_type} {prefix}{{a}}"),
        nested=lambda fn, fmt: _nested(fn, [fmt.replace("{a}", a) for a in axes]),
        shifted=_shifted, position_outputs=position_outputs,
        rank_code=_rank_code_osl(d),
        sign_bits=_weighted([(f"query.flip_{a}", 1 << i) for i, a in enumerate(axes)]),
        snoise_args={1: "q_x", 2: "q_x, q_y", 3: "point(q_x, q_y, q_z)",
                     4: "point(q_x, q_y, q_z), q_w"}[d],
        image_v="0.0" if d == 1 else "(float(cell_y) + 0.5) * size",
        centre=", ".join([f"(float(cell_{a}) + 0.5) * size" for a in AXES[:min(d, 3)]]
                         + ["0.0"] * (3 - min(d, 3))),
        seed_offset_mul=hashes.SEED_OFFSET_MUL, level_offset_mul=hashes.LEVEL_OFFSET_MUL,
        blender_offset_mask=hashes.BLENDER_OFFSET_MASK,
        blender5={k: h.name for k, h in hashes.BLENDER5_HASHES.items()},
        hash_branches=_hash_branches(d), pcg=_pcg_random_call(d),
    )


# --------------------------------------------------------------------------------------
# hashes


def _hash_function(hdef: hashes.HashDef) -> str:
    params = ", ".join(f"int {v}_in" for v in hdef.inputs)
    outs = ", ".join(f"output int {h}" for h in hdef.outputs)
    locals_ = sorted({stmt.split()[0] for stmt in hdef.statements()}
                     - set(hdef.inputs) - set(hdef.outputs))
    body = [f"    int {v} = {v}_in;" for v in hdef.inputs]
    if any("perm(" in stmt for stmt in hdef.statements()):
        body.append(_local_table("permutation_table", hashes.PERMUTATION_TABLE))
    if locals_:
        body.append(f"    int {', '.join(locals_)};")
    body += [f"    {stmt};" for stmt in hdef.statements()]
    return f"void {hdef.name}({params}, {outs})\n{{\n" + "\n".join(body) + "\n}\n"



def _hash_call(hdef: hashes.HashDef, d: int, outs: list[str]) -> str:
    """The call of a hash on a cell's d coordinates and the key extra: a hash with d + 1
    inputs takes (cells, extra); one with d folds extra into the last coordinate by xor
    (PCG4D in 4D), as the kernels' dispatch does."""
    cells = [f"cell_{a}" for a in AXES[:d]]
    if len(hdef.inputs) == d:
        cells[-1] += " ^ extra"
    else:
        cells.append("extra")
    return f"{hdef.name}({', '.join(cells + outs[:len(hdef.outputs)])})"


def _hash_branches(d: int) -> list[dict]:
    """cell_hash_Nd's dispatch over the hashes of dimension d that the Hash menu offers
    (generator/hashes.py HASHES): the default hash last, as the else of the others."""
    default = hashes.HASHES[(vocab.HASH.default, d)]
    branches = [dict(constant=vocab.HASH.constant(choice.identifier),
                     call=_hash_call(hashes.HASHES[(choice.identifier, d)], d, _HASH_OUTS))
                for choice in sorted(vocab.HASH.choices, key=lambda c: c.code)
                if (choice.identifier, d) in hashes.HASHES and choice.identifier != vocab.HASH.default]
    return branches + [dict(constant=None, call=_hash_call(default, d, _HASH_OUTS))]


_HASH_OUTS = ["hash_x", "hash_y", "hash_z", "hash_w"]


def _pcg_random_call(d: int) -> dict:
    """pcg_random_Nd's call of PCG (Blender hashes take Random from PCG)."""
    pcg = hashes.HASHES[("PCG", d)]
    outs = [f"bits_{k}" for k in range(len(pcg.outputs))]
    return dict(outs=", ".join(outs), call=_hash_call(pcg, d, outs))

# --------------------------------------------------------------------------------------
# per-dimension tables and traversal


def _tables_osl(d: int, uniform: bool = False) -> str:
    """The order tables; `uniform`: the optimal order's only (no Worley's, no children)."""
    T = tables(d)
    canonical = T.canonical_order
    order = [_pack_offset(T.neighbors[n]) | (int(n) << NEIGHBOR_ID_SHIFT)
             | (int(T.is_primary(n)) << PRIMARY_BIT) for n in canonical]
    worley = [_pack_offset(T.neighbors[n]) for n in T.worley_order]
    children = [w for n in range(T.n_neighbors) for w in _pack_children(T.depth_orders[n])]
    optimal = [
        "// Optimal order of the canonical region: offsets (3 bits per axis, + 2)\n"
        "// | neighbor id << NEIGHBOR_ID_SHIFT | PRIMARY_FLAG on primary neighbors.\n",
        _table("int", f"order_{d}d", order)]
    if d in REGION_TABLE_DIMENSIONS:
        optimal += [
            _comment("The same order for every region (the canonical row mapped by each region's "
                     f"symmetry): {math.factorial(d)} x {1 << d} rows, by rank code (the "
                     "permutation's index) and sign bits (query.row). Entries: real offsets | "
                     "canonical neighbor id << NEIGHBOR_ID_SHIFT | PRIMARY_FLAG. Read instead "
                     "of order_Nd: no symmetry decode per visit."),
            _table("int", f"region_order_{d}d", _region_rows(d))]
    title = f"// {d}D: {T.n_neighbors} neighbors, {T.n_primaries} primary, {T.n_regions} regions.\n"
    if uniform:
        return "".join([title, *optimal])
    return "".join([
        title,
        *optimal,
        "// Worley's fixed order: real offsets, packed as above.\n",
        _table("int", f"worley_order_{d}d", worley),
        f"// Children of each neighbor id nearest first (canonical region): child ids, 4 bits\n"
        f"// each, {_child_words(d)} int(s) per neighbor.\n",
        _table("int", f"child_order_{d}d", children),
    ])


def _rank_code(ranks) -> int:
    """The index in 0 .. d! - 1 of the permutation `ranks` (rank per real axis; its Lehmer
    code): axis a's digit is rank_a less the earlier axes' ranks below it, of weight
    (d - 1 - a)!. The last digit is always 0. The shader's rank_code (_rank_code_osl)."""
    d = len(ranks)
    return sum((r - sum(ranks[b] < r for b in range(a))) * math.factorial(d - 1 - a)
               for a, r in enumerate(ranks))


def _rank_code_osl(d: int) -> str:
    """_rank_code of the query's ranks, in OSL (comparisons are ints 0 or 1)."""
    terms = []
    for a, axis in enumerate(AXES[:d - 1]):
        digit = f"query.rank_{axis}" + "".join(
            f" - (query.rank_{b} < query.rank_{axis})" for b in AXES[:a])
        weight = math.factorial(d - 1 - a)
        terms.append(digit if weight == 1 else f"{weight} * ({digit})" if a else f"{weight} * {digit}")
    return " + ".join(terms) or "0"


def _region_rows(d: int) -> list[int]:
    """The optimal order of every region with real offsets, one row per rank code
    (_rank_code: the permutation's index) and sign bits: d! 2^d rows, none unused."""
    T = tables(d)
    rows = []
    for ranks in sorted(itertools.permutations(range(d)), key=_rank_code):
        perm = tuple(ranks.index(k) for k in range(d))  # canonical axis k -> real axis
        for signs in range(1 << d):
            region = T.permutations.index(perm) * (1 << d) + signs
            rows += [_pack_offset(T.neighbors[n]) | (int(c) << NEIGHBOR_ID_SHIFT)
                     | (int(T.is_primary(n)) << PRIMARY_BIT)
                     for n, c in zip(T.optimal_orders[region], T.canonical_order)]
    return rows


def _child_words(d: int) -> int:
    return max(1, (1 << d) // 8)





# --------------------------------------------------------------------------------------
# shared parts and the shader

def _literal(osl_type: str, value) -> str:
    if osl_type == "string":
        return '"' + str(value).replace("\\", "\\\\").replace('"', '\\"') + '"'
    if osl_type in ("int", "bool"):
        return str(int(value))
    if osl_type in ("vector", "point", "color"):
        return f"{osl_type}({', '.join(f'{float(v):.1f}' for v in value)})"
    return repr(float(value))


def _parameter_declaration(name: str) -> str:
    """One shader parameter with its default and help, from addon/vocabulary.py."""
    spec = vocab.parameter(name)
    osl_type = vocab.shader_type(name)
    if name == "Vector":  # unconnected: the shading point (the group feeds Generated)
        default = "P"
        help_text = spec.description
    elif isinstance(spec, vocab.MenuSetting):
        default, help_text = spec.constant(spec.default), spec.help
    else:
        default, help_text = _literal(osl_type, spec.default), spec.description
    # Cycles makes a Bool socket of an int with this widget.
    widget = ', string widget = "boolean"' if getattr(spec, "osl_type", None) == "bool" else ""
    # the help as adjacent string literals (OSL joins them), in lines of LINE_WIDTH
    lead = '        [[ string help = "'
    chunks = textwrap.wrap(help_text, LINE_WIDTH - len(lead) - len(widget) - 6,
                           break_on_hyphens=False, break_long_words=False)
    assert " ".join(chunks) == help_text, help_text  # words apart by single spaces
    literals = f'"\n{" " * (len(lead) - 1)}"'.join([c + " " for c in chunks[:-1]] + chunks[-1:])
    return f'    {osl_type} {name} = {default}\n{lead}{literals}"{widget} ]],'


def _menu_code(setting: "vocab.MenuSetting") -> str:
    """The parameter's code if it names an offered choice, else the default's code."""
    name, codes = setting.parameter, sorted(c.code for c in setting.choices)
    lo, hi = setting.constant(setting.by_code(codes[0]).identifier), \
        setting.constant(setting.by_code(codes[-1]).identifier)
    if codes == list(range(codes[0], codes[-1] + 1)):
        valid = f"{name} >= {lo} && {name} <= {hi}"
    else:
        valid = " || ".join(f"{name} == {setting.constant(setting.by_code(c).identifier)}"
                            for c in codes)
    return f"({valid}) ? {name} : {setting.constant(setting.default)}"


def _value_code(value: "vocab.ValueInput") -> str:
    """A float/int setting after its if_not_finite and clamp rules."""
    expr = value.parameter
    if value.if_not_finite is not None:
        expr = f"isfinite({expr}) ? {expr} : {_literal(value.osl_type, value.if_not_finite)}"
    if value.clamp is not None:
        lo, hi = (_literal(value.osl_type, v) for v in value.clamp)
        expr = f"clamp({expr}, {lo}, {hi})"
    return expr


def _code_constants() -> str:
    lines = ["// Codes of the menu settings (addon/vocabulary.py; reserved codes are kept for\n"
             "// planned choices and mean the default until then).\n"]
    for setting in vocab.MENU_SETTINGS:
        lines += [f"#define {name} {code}\n" for name, code in setting.constants()]
    return "".join(lines) + "\n"


def _worley_ring1(d: int) -> int:
    """How many of Worley's order's first entries are ring 1 (the 3^d block's); the rest
    are ring 2."""
    T = tables(d)
    rings = [max(abs(int(c)) for c in T.neighbors[i]) for i in T.worley_order]
    count = 3 ** d - 1
    assert rings == [1] * count + [2] * (len(rings) - count), "Worley's order: ring 1 first"
    return count


def _constants() -> str:
    defines = [
        ("UNIT", "(1.0 / 16777216.0)", "hash ints are in [0, 2^24): exact floats in [0, 1)"),
        ("BLENDER_SCALE", "(1.0 / 2147483648.0)", "Blender 5's 1.0 / (float)0x7FFFFFFF"),
        ("SALT_POINT", hashes.SALT_POINT, "what a cell's hash is for"),
        ("SALT_SPLIT", hashes.SALT_SPLIT, ""),
        ("SALT_COLOR", hashes.SALT_COLOR, ""),
        ("SALT_RANDOM", hashes.SALT_RANDOM, ""),
        ("BIG", "1e30", "no point yet"),
        ("LOCAL_MAX", "(1.0 - 1.0 / 16777216.0)", "the largest float below 1"),
        ("OFFSET_MASK", (1 << OFFSET_BITS) - 1, "an order entry: offset + 2 per axis in 3 bits"),
        ("OFFSET_BIAS", 2, ""),
        ("NEIGHBOR_ID_SHIFT", NEIGHBOR_ID_SHIFT, "and the neighbor id above them"),
        ("NEIGHBOR_ID_MASK", 1023, ""),
        ("PRIMARY_FLAG", 1 << PRIMARY_BIT, "set on primary neighbors (stop test)"),
        ("WALK_OWN_LEAF", 0, "phases of the search"),
        ("WALK_NEIGHBORHOOD", 1, ""),
        ("WALK_RINGS", 2, ""),
        ("WALK_DONE", 3, ""),
        ("TWO_PASS_NONE", 0, "second passes: none (F1-F4, F2-F1, Smooth F1 with s = 0)"),
        ("TWO_PASS_RADIUS", 1, "every point within a bound (Smooth F1, Distance to Edge)"),
        ("TWO_PASS_QUERY", 2, "a second query at the nearest point (N-Sphere Radius)"),
        ("BLENDER_EDGE_SEPARATION", "1e-4", "Blender's Distance to Edge skips points this close"),
        ("BOX_TEST_EXPONENT", repr(metrics.BOX_TEST_EXPONENT), "box-test every neighbor up to this p"),
        ("STAR_WALK_DIMENSIONS", metrics.STAR_WALK_DIMENSIONS, "p < 1: one block, no order, from 2D"),
        ("WINDOW_WALK_DIMENSIONS", metrics.WINDOW_WALK_DIMENSIONS, "Manhattan: the 3^d window from 2D"),
    ] + [(f"NEIGHBORS_{d}D", tables(d).n_neighbors, "size of the radius-2 neighborhood" if d == 2 else "")
         for d in DIMENSIONS] + [
        (f"WORLEY_RING1_{d}D", _worley_ring1(d), "Worley's order: ring 1 first, then ring 2" if d == 1 else "")
        for d in DIMENSIONS]
    return "".join(f"#define {name} {value}" + (f"  // {why}" if why else "") + "\n"
                   for name, value, why in defines) + "\n"


# The octave loop of the shader (Blender's Fractal Voronoi arithmetic); {dispatch}: the call.

def _dispatch(dimensions: tuple[int, ...], indent: str, outputs: str) -> str:
    """The call of cellular_{d}d for the query's dimensions (3D when out of range)."""
    coords = {1: "coord[3]", 2: "coord[0], coord[1]", 3: "coord[0], coord[1], coord[2]",
              4: "coord[0], coord[1], coord[2], coord[3]"}
    call = {d: f"cellular_{d}d(settings, {coords[d]}, {outputs}, Radius);" for d in dimensions}
    if len(dimensions) == 1:
        return indent + call[dimensions[0]]
    comments = {1: "  // W alone, as Blender's 1D"}
    branches = [d for d in sorted(dimensions) if d != 3]
    lines = []
    for k, d in enumerate(branches):
        lines.append(f"{indent}{'if' if k == 0 else 'else if'} (dims == DIMENSIONS_{d}D){comments.get(d, '')}")
        lines.append(f"{indent}    {call[d]}")
    lines += [f"{indent}else", f"{indent}    {call[3]}"]
    return "\n".join(lines)



class _Lazy(dict):
    """A mapping that computes an entry when a template reads it."""

    def __init__(self, compute):
        super().__init__()
        self.compute = compute

    def __missing__(self, key):
        return self.compute(key)


def _shader(variant: ShaderVariant = FULL) -> str:
    v = {value.parameter: value for value in vocab.VALUE_INPUTS}
    outputs = "\n".join(
        f"    output {o.osl_type} {o.parameter} = {_literal(o.osl_type, (0, 0, 0)) if o.osl_type != 'float' else '0.0'}"
        + ("," if k + 1 < len(vocab.OUTPUTS) else ")")
        for k, o in enumerate(vocab.OUTPUTS))
    if len(variant.dimensions) == 1:
        dims_code = f"DIMENSIONS_{variant.dimensions[0]}D;  // this variant's only dimension"
    else:
        dims_code = _menu_code(vocab.MENU_BY_PARAMETER["Dimensions"]) + ";"
    if variant.core:
        dispatch = _dispatch(variant.dimensions, "    ",
                             "total_distance, cell_color, position, position_w, total_random")
    else:
        dispatch = _dispatch(variant.dimensions, "        ",
                             "octave_distance, octave_color, octave_position, octave_w, octave_random")
    return _render(
        "shader.osl.j2", shader_name=variant.shader, core=variant.core,
        declarations="\n".join(_parameter_declaration(name) for name in vocab.SHADER_INPUTS),
        outputs=outputs, dims_code=dims_code, dispatch=dispatch,
        coord_limit=f"{COORD_LIMIT:.1f}",
        menu={name: _menu_code(setting) for name, setting in vocab.MENU_BY_PARAMETER.items()},
        value=_Lazy(lambda name: _value_code(v[name])),
        gradient_if_not_finite=_literal("float", v["DensityGradient"].if_not_finite))

def _comment(text: str, width: int = LINE_WIDTH) -> str:
    """text as // lines of at most `width` characters."""
    return "".join(f"// {line}\n" for line in textwrap.wrap(text, width - 3, break_on_hyphens=False))


def header(source_files, variant: ShaderVariant = FULL) -> str:
    dims = [d for d in DIMENSIONS if d in variant.dimensions]
    if variant == FULL:
        what = "its eight features on a uniform or adaptive grid in 1D to 4D."
    else:
        what = f"{variant.label[len('Cellular Noise '):]}: a variant of {FULL.file}."
    features = ", ".join(c.label for c in sorted(vocab.FEATURE.choices, key=lambda c: c.code))
    region_dims = [d for d in dims if d in REGION_TABLE_DIMENSIONS]
    symmetric_dims = [d for d in dims if d not in REGION_TABLE_DIMENSIONS]
    stored = ([f"{', '.join(f'{d}D' for d in region_dims)}: every region's optimal order "
               "(region_order_Nd)"] if region_dims else []) + (
        [f"{', '.join(f'{d}D' for d in symmetric_dims)}: the canonical region's (order_Nd), "
         "the others by symmetry"] if symmetric_dims else [])
    sizes = ", ".join(f"{d}D {tables(d).n_regions} regions x {tables(d).n_neighbors} neighbors"
                      for d in dims)
    text = (
        "// Cellular Noise: fast and adaptive procedural cellular noise (Jonchier, Derouet-Jourdan\n"
        f"// and Salvati, JCGT 2019), {what}\n"
        "//\n"
        "// GENERATED FILE, DO NOT EDIT. Written by `python -m generator` (generator/emit_osl.py)\n"
        + _comment(f"from the OSL templates osl/src/*.osl.j2 ({', '.join(source_files)}) and the data of "
                   "addon/vocabulary.py, addon/shader_variants.py, generator/tables.py and "
                   "generator/hashes.py: edit those, then run it.")
        + "// Self-contained: paste it into a Text datablock and use it in a Script node.\n"
        + (_comment(f"Features: {features}.") if variant == FULL else "")
        + _comment(f"Tables: {sizes}; stored: {'; '.join(stored)}.")
        + ("" if variant == FULL else
           "// A variant computes fewer settings (addon/shader_variants.py) and gives the full\n"
           "// shader's outputs for those: a smaller shader is quicker to optimise and JIT.\n"
           + ("// Core: F1-F4 and F2-F1 only, one octave (Detail 0).\n" if variant.core and not variant.uniform else "")
           + ("// Uniform: F1-F4 and F2-F1 only, Euclidean or Chebychev, the uniform grid in the\n"
              "// optimal order, one octave; no exactness rings (shader_variants.rings_unneeded).\n"
              if variant.uniform else ""))
    )
    return text


def generate() -> dict[str, str]:
    """File name -> text of every file in osl/: the full shader and its variants."""
    return {variant.file: _variant_text(variant) for variant in shader_variants.VARIANTS}


def _variant_text(variant: ShaderVariant) -> str:
    dims = [d for d in sorted(DIMENSIONS) if d in variant.dimensions]
    hash_defs = [_hash_function(hdef) for hdef in dict.fromkeys(hashes.HASHES.values())]
    parts = [
        header(_source_files(), variant),
        '\n#include "stdosl.h"\n\n',
        _constants(),
        _code_constants(),
        "// ---- hashes (generator/hashes.py) ------------------------------------------------\n\n",
        hashes.HELPERS_OSL, "\n",
        "// The permutation of 0..255 of the PERMUTATION hash, read from the table each hash\n"
        "// function that uses it declares once (a macro: no accessor inlined per lookup);\n"
        "// callers mask the index.\n",
        "#define perm(index) permutation_table[(index)]\n\n",
        "\n".join(hash_defs), "\n",
        "\n".join(_render("cell_hash.osl.j2", **_dimension_context(d)) for d in dims), "\n",
        "\n".join(f"// Blender 5.x's point hash hash_int{n}_to_vector{n} (its node_hash.h).\n"
                  + _hash_function(hdef) for n, hdef in hashes.BLENDER5_HASHES.items()), "\n",
        "\n".join(_render("cell_fractions.osl.j2", **_dimension_context(d)) for d in dims), "\n",
        "\n".join(_render("blender_point_color.osl.j2", **_dimension_context(d)) for d in dims), "\n",
        _render("common.osl.j2"),
        _render("metric_axis.osl.j2"),
        _render("structs.osl.j2"),
    ]
    for d in dims:
        parts.append(f"\n// ---- {d}D tables (generator/tables.py) ----------------------------------------\n\n")
        parts.append(_tables_osl(d, variant.uniform))
        parts.append(_render("dimension.osl.j2", **_dimension_context(d, variant.core, variant.uniform)))
    parts.append(_shader(variant))
    text = without_uncalled_functions("".join(parts))
    return wrapped(re.sub(r"\n{3,}", "\n\n", text))  # at most one blank line


# --------------------------------------------------------------------------------------
# what a variant does not call

_DEFINITION = re.compile(r"^(?!shader\b|struct\b)\w+ (\w+)\(")
_CALL = re.compile(r"\b(\w+)\s*\(")


def _functions(lines: list[str]) -> dict[str, tuple[int, int]]:
    """Function name -> (first line, end line) of its definition with the comment
    lines right above it."""
    spans = {}
    for i, line in enumerate(lines):
        match = _DEFINITION.match(line)
        if not match:
            continue
        end = i
        while not (lines[end] == "}" or (end == i and line.rstrip().endswith("}"))):
            end += 1
        start = i
        while start > 0 and lines[start - 1].startswith("//"):
            start -= 1
        spans[match.group(1)] = (start, end + 1)
    return spans


def _called(text: str) -> set[str]:
    return set(_CALL.findall(re.sub(r"//[^\n]*", "", text)))


def without_uncalled_functions(text: str) -> str:
    """The shader without the functions it never calls (directly or not): every variant
    is rendered from the same templates."""
    lines = text.split("\n")
    spans = _functions(lines)
    shader = next(i for i, line in enumerate(lines) if line.startswith("shader "))
    reached, todo = set(), _called("\n".join(lines[shader:]))
    while todo:
        name = todo.pop()
        if name in reached or name not in spans:
            continue
        reached.add(name)
        start, end = spans[name]
        todo |= _called("\n".join(lines[start:end]))
    dropped = set()
    for name, (start, end) in spans.items():
        if name not in reached:
            # the definition, and the blank line after it
            dropped |= set(range(start, end + (end < len(lines) and lines[end] == "")))
    return "\n".join(line for i, line in enumerate(lines) if i not in dropped)


# --------------------------------------------------------------------------------------
# lines of at most LINE_WIDTH characters

_BREAK_BEFORE = (" || ", " && ", " | ", " + ", " - ", " ? ", " : ")


def _breaks(line: str) -> list[tuple[int, int, int]]:
    """(depth, position, column of the innermost open parenthesis) where the code line
    may break: after a comma or before a binary operator, outside string literals."""
    found, opened, in_string = [], [], False
    for i, ch in enumerate(line):
        if ch == '"':
            in_string = not in_string
        if in_string:
            continue
        if ch in "([{":
            opened.append(i)
        elif ch in ")]}" and opened:
            opened.pop()
        column = opened[-1] + 1 if opened else None
        if line.startswith(", ", i):
            found.append((len(opened), i + 2, column))
        elif any(line.startswith(op, i) for op in _BREAK_BEFORE):
            found.append((len(opened), i + 1, column))
    return found


def _wrap_code(line: str) -> list[str]:
    """A code line broken at its shallowest breaks that fit; continued under its innermost
    open parenthesis (8 more spaces at the top level or when that is too deep, the same
    indent inside a list opened above)."""
    indent = len(line) - len(line.lstrip())
    lines = []
    while len(line) > LINE_WIDTH:
        start = len(line) - len(line.lstrip()) + 2  # not before the line's first token
        fitting = [b for b in _breaks(line) if start < b[1] <= LINE_WIDTH]
        if not fitting:
            break
        depth = min(b[0] for b in fitting)
        _, position, column = max(b for b in fitting if b[0] == depth)
        head, rest = line[:position].rstrip(), line[position:].lstrip()
        if column is None and line[position - 2:position] == ", ":
            column = start - 2  # inside a list opened on a line above: its own indent
        elif column is None or column > LINE_WIDTH // 2:
            column = indent + 8
        if column + len(rest) >= len(line):  # no shorter: leave it
            break
        lines.append(head)
        line = " " * column + rest
    return lines + [line]


def _wrap_comment(line: str) -> list[str]:
    indent = line[:len(line) - len(line.lstrip())]
    return textwrap.wrap(line.strip()[3:], LINE_WIDTH - len(indent) - 3,
                         initial_indent=indent + "// ", subsequent_indent=indent + "// ",
                         break_on_hyphens=False, break_long_words=False)


def _open_parentheses(line: str) -> int:
    code = re.sub(r'"[^"]*"', "", line).split("//")[0]
    return code.count("(") - code.count(")")


def _joined_lists(lines: list[str]) -> list[str]:
    """Each parameter or argument list on one line, up to the shader's own parameters
    (wrapped() breaks the long ones again): the templates break them where a
    dimension's lists are longest."""
    out = []
    for k, line in enumerate(lines):
        if line.startswith("shader "):
            return out + lines[k:]
        previous = out[-1] if out else ""
        if (previous.endswith(",") and not previous.lstrip().startswith("//")
                and _open_parentheses(previous) > 0):
            out[-1] = previous + " " + line.strip()
        else:
            out.append(line)
    return out


def wrapped(text: str) -> str:
    """text with its long lines broken: comments by words, code at commas and operators;
    a comment after code goes on its own line above it."""
    out = []
    for line in _joined_lists(text.split("\n")):
        if len(line) <= LINE_WIDTH or line.lstrip().startswith("#"):
            out.append(line)
            continue
        code, sep, comment = line.partition("  // ")
        if line.lstrip().startswith("//"):
            out += _wrap_comment(line)
        elif sep and '"' not in code:
            indent = code[:len(code) - len(code.lstrip())]
            out += _wrap_comment(f"{indent}// {comment}") + _wrap_code(code.rstrip())
        else:
            out += _wrap_code(line)
    return "\n".join(out)

"""Writes the OSL of the Cellular Noise node from the generator's definitions.

One shader, ``cellular_noise``, self-contained (it includes only stdosl.h): the hashes
are emitted from ``hashes`` (the same statement text the reference executes), the
tables from ``tables``, and the traversal below mirrors ``reference`` step for step.
Per dimension the code is written out from one set of templates (axes named x, y, z, w),
so each dimension gets small, fully scalar functions: no array is indexed by a run-time
value in the hot loop (Cycles range-checks such accesses) except the order table itself.

Arithmetic is cell-local, as in Blender's Voronoi: a point's offset from the query is
(integer cell difference) + (position in the cell) - (query's position in its cell), so
it stays exact however far the query is from the origin.

Dimension, feature, metric, grid and traversal are shader parameters: when they are
constants (unconnected, or constant-folded Menu Switches), OSL's runtime optimizer
removes the branches that are not taken, so one file serves every setting.

Templates are Python f-strings throughout; ``_axes`` repeats a line per axis.
"""
from __future__ import annotations

from . import hashes
from addon import shader_variants
from addon import vocabulary as vocab
from addon.shader_variants import FULL, ShaderVariant
from addon.vocabulary import COORD_LIMIT, MAX_DEPTH

from .tables import DIMENSIONS, tables

SHADER_NAME = FULL.shader
OSL_FILE = FULL.file

AXES = "xyzw"
OFFSET_BITS = 3  # each canonical offset coordinate + 2, in 3 bits
NEIGHBOR_ID_SHIFT = 12  # 10 bits of neighbor id (608 < 1024)
PRIMARY_BIT = 22        # set on primary neighbors: the loop tests their threshold
STACK_BITS = 5          # the descent's next-child index per level (0 .. 2^d) in 5 bits
# Dimensions whose shader holds the optimal order of every region (2D 8 x 20, 3D 72 x 116
# entries): no symmetry decode per visit. 4D (384 x 608) maps the canonical row instead.
REGION_TABLE_DIMENSIONS = (1, 2, 3)
# Order of the per-dimension code in the file: 2D first (the first occurrence of a line is
# 2D's, which tests/test_osl_mutants_are_detected.py mutates), 1D last.
EMIT_ORDER = tuple(sorted(DIMENSIONS, key=lambda d: (d == 1, d)))


def _axes(d: int, line, sep: str = "\n") -> str:
    """line(axis) for each axis name of dimension d, joined."""
    return sep.join(line(a) for a in AXES[:d])


def _names(d: int, prefix: str) -> str:
    return _axes(d, lambda a: f"{prefix}{a}", ", ")


def _params(d: int, osl_type: str, prefix: str) -> str:
    return _axes(d, lambda a: f"{osl_type} {prefix}{a}", ", ")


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


def _table(kind: str, name: str, values, per_line: int = 12) -> str:
    """A table as an accessor function: OSL has no global variables, and a local array
    initialised from constants is folded into a constant by OSL's optimizer."""
    text = [str(int(v)) if kind == "int" else f"{float(v):.1f}" for v in values]
    rows = [", ".join(text[i:i + per_line]) for i in range(0, len(text), per_line)]
    body = ",\n        ".join(rows)
    return (f"{kind} {name}(int i)\n{{\n    {kind} table[{len(text)}] = {{\n        {body}\n    }};\n"
            f"    return table[i];\n}}\n")


def _local_table(name: str, values, per_line: int = 16) -> str:
    """A local int array initialised from constants (folded by OSL's optimizer)."""
    text = [str(int(v)) for v in values]
    rows = [", ".join(text[i:i + per_line]) for i in range(0, len(text), per_line)]
    body = ",\n        ".join(rows)
    return f"    int {name}[{len(text)}] = {{\n        {body}\n    }};"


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


def _cell_hash(d: int) -> str:
    """cell_hash_Nd(hash, cell, level, seed, salt) -> 4 ints in [0, 2^24)."""
    cells = _names(d, "cell_")
    pcg, mcg = hashes.HASHES[("PCG", d)], hashes.HASHES[("MCG", d)]
    permutation = hashes.HASHES[("PERMUTATION", d)]
    pcg_args = "cell_x, cell_y, cell_z, cell_w ^ extra" if d == 4 else f"{cells}, extra"
    outs = ["hash_x", "hash_y", "hash_z", "hash_w"]
    return f"""\
void cell_hash_{d}d(int hash, {_params(d, "int", "cell_")}, int level, int seed, int salt,
                  output int hash_x, output int hash_y, output int hash_z, output int hash_w)
{{
    int extra = key_extra(seed, level, salt);
    hash_w = 0;
    if (hash == HASH_MCG)
        {mcg.name}({cells}, extra, {", ".join(outs[:len(mcg.outputs)])});
    else if (hash == HASH_PERMUTATION)
        {permutation.name}({cells}, extra, {", ".join(outs[:len(permutation.outputs)])});
    else
        {pcg.name}({pcg_args}, {", ".join(outs[:len(pcg.outputs)])});
}}
"""


def _blender_key(d: int) -> str:
    """The keys of a cell under a Blender hash: translated by the seed's and level's offset."""
    return _axes(d, lambda a: (
        f"    int key_{a} = cell_{a} + ((seed * {hashes.SEED_OFFSET_MUL[AXES.index(a)]} + level * "
        f"{hashes.LEVEL_OFFSET_MUL[AXES.index(a)]}) & {hashes.BLENDER_OFFSET_MASK});"))


def _blender_fractions(d: int) -> str:
    """Blender's point fractions or Color of a key (node_hash.h, node_voronoi.h)."""
    if d == 1:  # 5.x and 4.x alike: hash_float_to_float, hash_float_to_color
        return """    float key = float(key_x);
    fraction_x = hashnoise(key);
    if (salt == SALT_COLOR) {
        fraction_y = hashnoise(key, 1.0);
        fraction_z = hashnoise(key, 2.0);
    }"""
    keys = _names(d, "key_")
    fractions = _names(d, "fraction_")
    ints = _names(d, "bits_")
    to_float = _axes(d, lambda a: f"            fraction_{a} = float(bits_{a}) * BLENDER_SCALE;")
    if d == 2:
        blender5 = f"""        int bits_x, bits_y, bits_z;
        if (salt == SALT_COLOR) {{  // hash_int2_to_color: hash_int3_to_vector3(x, y, 0)
            {hashes.BLENDER5_3D.name}(key_x, key_y, 0, bits_x, bits_y, bits_z);
            fraction_z = float(bits_z) * BLENDER_SCALE;
        }} else {{
            {hashes.BLENDER5_2D.name}(key_x, key_y, bits_x, bits_y);
        }}
        fraction_x = float(bits_x) * BLENDER_SCALE;
        fraction_y = float(bits_y) * BLENDER_SCALE;"""
        blender4 = """        point key = point(float(key_x), float(key_y), 1.0);
        fraction_x = hashnoise(key[0], key[1]);
        fraction_y = hashnoise(key);
        if (salt == SALT_COLOR)
            fraction_z = hashnoise(point(key[0], key[1], 2.0));"""
    elif d == 3:
        blender5 = f"""        int {ints};  // the Color is the point's hash
        {hashes.BLENDER5_3D.name}({keys}, {ints});
{to_float.replace("            ", "        ")}"""
        blender4 = """        point key = point(float(key_x), float(key_y), float(key_z));
        fraction_x = hashnoise(key);
        fraction_y = hashnoise(key, 1.0);
        fraction_z = hashnoise(key, 2.0);"""
    else:
        blender5 = f"""        int {ints};
        {hashes.BLENDER5_4D.name}({keys}, {ints});
{to_float.replace("            ", "        ")}
        if (salt == SALT_COLOR)  // hash_int4_to_color: the first three
            fraction_w = 0.0;"""
        blender4 = """        float x = float(key_x), y = float(key_y), z = float(key_z), w = float(key_w);
        fraction_x = hashnoise(point(x, y, z), w);
        if (salt == SALT_COLOR) {  // hash_vector4_to_color
            fraction_y = hashnoise(point(z, x, w), y);
            fraction_z = hashnoise(point(w, z, y), x);
        } else {  // hash_vector4_to_vector4
            fraction_y = hashnoise(point(w, x, y), z);
            fraction_z = hashnoise(point(z, w, x), y);
            fraction_w = hashnoise(point(y, z, w), x);
        }"""
    del fractions
    return f"""    if (hash == HASH_BLENDER_5) {{
{blender5}
    }} else {{
{blender4}
    }}"""


def _blender_point_color(d: int) -> str:
    """blender_point_color_Nd: a level-0 cell's point fractions and Color under a Blender
    hash in one go, each hash computed once where the two share it (the Smooth F1 replay)."""
    ints = _names(d, "bits_")
    unit = lambda a: f"float(bits_{a}) * BLENDER_SCALE"  # noqa: E731
    if d == 1:
        body = """    float key = float(key_x);
    fraction_x = hashnoise(key);
    cell_color = color(fraction_x, hashnoise(key, 1.0), hashnoise(key, 2.0));"""
    elif d == 2:
        body = f"""    if (hash == HASH_BLENDER_5) {{
        int bits_x, bits_y, bits_z;
        {hashes.BLENDER5_2D.name}(key_x, key_y, bits_x, bits_y);
        fraction_x = {unit("x")};
        fraction_y = {unit("y")};
        {hashes.BLENDER5_3D.name}(key_x, key_y, 0, bits_x, bits_y, bits_z);
        cell_color = color({unit("x")}, {unit("y")}, {unit("z")});
    }} else {{
        point key = point(float(key_x), float(key_y), 1.0);
        fraction_x = hashnoise(key[0], key[1]);
        fraction_y = hashnoise(key);
        cell_color = color(fraction_x, fraction_y, hashnoise(point(key[0], key[1], 2.0)));
    }}"""
    elif d == 3:
        body = f"""    if (hash == HASH_BLENDER_5) {{
        int {ints};
        {hashes.BLENDER5_3D.name}({_names(d, "key_")}, {ints});
{_axes(d, lambda a: f"        fraction_{a} = {unit(a)};")}
    }} else {{
        point key = point(float(key_x), float(key_y), float(key_z));
        fraction_x = hashnoise(key);
        fraction_y = hashnoise(key, 1.0);
        fraction_z = hashnoise(key, 2.0);
    }}
    cell_color = color(fraction_x, fraction_y, fraction_z);  // the point's hash"""
    else:
        body = f"""    if (hash == HASH_BLENDER_5) {{
        int {ints};
        {hashes.BLENDER5_4D.name}({_names(d, "key_")}, {ints});
{_axes(d, lambda a: f"        fraction_{a} = {unit(a)};")}
        cell_color = color(fraction_x, fraction_y, fraction_z);
    }} else {{
        float x = float(key_x), y = float(key_y), z = float(key_z), w = float(key_w);
        fraction_x = hashnoise(point(x, y, z), w);
        fraction_y = hashnoise(point(w, x, y), z);
        fraction_z = hashnoise(point(z, w, x), y);
        fraction_w = hashnoise(point(y, z, w), x);
        cell_color = color(fraction_x, hashnoise(point(z, x, w), y), hashnoise(point(w, z, y), x));
    }}"""
    return f"""// A level-0 cell's point fractions and Color under a Blender hash (as blender_fractions_{d}d
// gives them), each hash computed once where the two share it (the Smooth F1 replay).
void blender_point_color_{d}d(int hash, {_params(d, "int", "cell_")}, int seed,
                             output float fraction_x, output float fraction_y,
                             output float fraction_z, output float fraction_w,
                             output color cell_color)
{{
    fraction_x = 0.0;
    fraction_y = 0.0;
    fraction_z = 0.0;
    fraction_w = 0.0;
    int level = 0;
{_blender_key(d)}
{body}
}}
"""


def _cell_fractions(d: int) -> str:
    """blender_fractions_Nd, cell_fractions_Nd and random_value_Nd: what a cell's hash gives."""
    cells = _names(d, "cell_")
    pcg = hashes.HASHES[("PCG", d)]
    pcg_args = "cell_x, cell_y, cell_z, cell_w ^ extra" if d == 4 else f"{cells}, extra"
    pcg_outs = ", ".join(f"bits_{k}" for k in range(len(pcg.outputs)))
    fractions = "output float fraction_x, output float fraction_y, output float fraction_z,\n" \
        "                        output float fraction_w"
    return f"""// Blender's point fractions (want_color 0) or Color of cell (cell, level), as its Voronoi
// Texture computes them from the cell's key (docs/blender_pattern.md).
void blender_fractions_{d}d(int hash, {_params(d, "int", "cell_")}, int level, int seed,
                           int want_color, {fractions})
{{
    fraction_x = 0.0;
    fraction_y = 0.0;
    fraction_z = 0.0;
    fraction_w = 0.0;
    int salt = want_color ? SALT_COLOR : SALT_POINT;
{_blender_key(d)}
{_blender_fractions(d)}
}}

// The hash of cell (cell, level) as 4 floats in [0, 1]: the fractions of its feature point
// (SALT_POINT; placed by jitter), its Color (SALT_COLOR) or Random (the first of
// SALT_RANDOM). Our hashes: ints in [0, 2^24) times UNIT; Blender's: blender_fractions
// for the point and the Color, PCG for Random.
void cell_fractions_{d}d(int hash, {_params(d, "int", "cell_")}, int level, int seed, int salt,
                        {fractions})
{{
    int blender = hash == HASH_BLENDER_5 || hash == HASH_BLENDER_4;
    if (blender && salt != SALT_RANDOM) {{
        blender_fractions_{d}d(hash, {cells}, level, seed, salt == SALT_COLOR,
                              fraction_x, fraction_y, fraction_z, fraction_w);
        return;
    }}
    int hash_x, hash_y, hash_z, hash_w;
    cell_hash_{d}d(blender ? HASH_PCG : hash, {cells}, level, seed, salt, hash_x, hash_y, hash_z, hash_w);
{_axes(4, lambda a: f"    fraction_{a} = float(hash_{a}) * UNIT;")}
}}

// PCG's Random value of a cell (Random under a Blender hash; for the Smooth F1 replay).
float pcg_random_{d}d({_params(d, "int", "cell_")}, int level, int seed)
{{
    int extra = key_extra(seed, level, SALT_RANDOM);
    int {pcg_outs};
    {pcg.name}({pcg_args}, {pcg_outs});
    return float(bits_0) * UNIT;
}}
"""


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
            "// The same order for every region (the canonical row mapped by each region's\n"
            "// symmetry), rows by rank code and sign bits (query.row): real offsets | canonical\n"
            "// neighbor id << NEIGHBOR_ID_SHIFT | PRIMARY_FLAG. Read instead of order_Nd: no\n"
            "// symmetry decode per visit.\n",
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


def _rank_code_count(d: int) -> int:
    return d ** (d - 1)


def _region_rows(d: int) -> list[int]:
    """The optimal order of every region with real offsets, one row per rank code
    (sum of rank_a * d^a over the first d - 1 axes) and sign bits; rows of codes that
    are no permutation are zeros (never read)."""
    T = tables(d)
    rows = []
    for code in range(_rank_code_count(d)):
        ranks = [(code // d ** a) % d for a in range(d - 1)]
        ranks.append(next((r for r in range(d) if r not in ranks), -1))
        is_permutation = sorted(ranks) == list(range(d))
        for signs in range(1 << d):
            if not is_permutation:
                rows += [0] * T.n_neighbors
                continue
            perm = tuple(ranks.index(k) for k in range(d))  # canonical axis k -> real axis
            region = T.permutations.index(perm) * (1 << d) + signs
            rows += [_pack_offset(T.neighbors[n]) | (int(c) << NEIGHBOR_ID_SHIFT)
                     | (int(T.is_primary(n)) << PRIMARY_BIT)
                     for n, c in zip(T.optimal_orders[region], T.canonical_order)]
    return rows


def _child_words(d: int) -> int:
    return max(1, (1 << d) // 8)


def _query_struct() -> str:
    axes4 = lambda fmt: " ".join(fmt.format(a) for a in AXES)  # noqa: E731
    return f"""\
// One query, prepared once: its level-0 cell and position in it, its leaf, the
// symmetry that maps the canonical region's order onto its own region, and the
// per-axis gap terms (metric-value form) from which the traversal tests neighbors.
struct Query {{
    {axes4("int cell_{};")}         // level-0 cell
    {axes4("float local_{};")}     // position in the level-0 cell, [0, 1)
    int level;                     // leaf level (0 on the uniform grid)
    {axes4("int leaf_{};")}         // leaf cell at that level
    // Canonical axis k is real axis a when rank_a == k; the real offset along a is
    // sign_a * canonical offset k, and a child bit along a is canonical bit k ^ flip_a.
    {axes4("int shift_{};")}       // 3 * rank: where the offset of axis a is in an entry
    {axes4("int sign_{};")}
    {axes4("int rank_{};")}
    {axes4("int flip_{};")}
    int row;                       // 2D, 3D: start of the region's row in region_order
    // Metric value of the gap from the query to the neighbor slab at offset -2, -1, +1, +2.
    {axes4("float gap_minus2_{};")}
    {axes4("float gap_minus1_{};")}
    {axes4("float gap_plus1_{};")}
    {axes4("float gap_plus2_{};")}
    float outside;                 // metric value below which nothing outside the neighborhood is
    float ring2_gap;               // metric-value gap to the neighborhood's ring 2 (Worley's order)
    float margin;                  // distance from the query to its level-0 cell's boundary
}};

// The n nearest points so far: metric values ascending, and their leaves (slot k:
// value_k, level_k and cell cell_x_k, ...). Scalars, not arrays: no run-time indices.
struct Nearest {{
    float value_0, value_1, value_2, value_3;
    int level_0, level_1, level_2, level_3;
    int cell_x_0, cell_y_0, cell_z_0, cell_w_0;
    int cell_x_1, cell_y_1, cell_z_1, cell_w_1;
    int cell_x_2, cell_y_2, cell_z_2, cell_w_2;
    int cell_x_3, cell_y_3, cell_z_3, cell_w_3;
    // The second pass (Smooth F1, Distance to Edge, N-Sphere Radius; docs/features.md):
    // pass 2 once it runs; the nearest point p1 (leaf, offset from the query); F1 (Smooth
    // F1) or d1 (Distance to Edge); E so far; Smooth F1's weighted sums.
    int pass;
    int p1_level, p1_cell_x, p1_cell_y, p1_cell_z, p1_cell_w;
    float p1_delta_x, p1_delta_y, p1_delta_z, p1_delta_w;
    float f1, value_p1, edge, weight;
    color color_sum;
    point position_sum;
    float w_sum, random_sum;
}};

// Where the search is: the own leaf, the neighborhood (position in the order), the
// exactness rings (ring and position in its (2 ring + 1)^d block), then done; and the
// subtree being searched on the adaptive grid (top < 0: none).
struct Walk {{
    int phase;
    int position;
    int ring;
    int index;
    int top;                       // depth in the subtree
    int stack;                     // next child index per depth, 5 bits each
    {axes4("int parent_{};")}
    int parent_level;
    int order_at;                  // the neighbor's child order (< 0: 0, 1, 2, ...)
    {axes4("int via_{};")}         // the neighbor cell that reached a coarser leaf
    // The box test of the parent's children, per axis: the metric term of the gap to the
    // lower (low) and upper (high) half; stale: the parent changed since.
    int stale;
    {axes4("float low_{};")}
    {axes4("float high_{};")}
}};

float nth_value(int n, Nearest nearest)
{{
    if (n == 1)
        return nearest.value_0;
    if (n == 2)
        return nearest.value_1;
    if (n == 3)
        return nearest.value_2;
    return nearest.value_3;
}}

// The bound of a fixed-radius pass, where the walk reads F_n (slot n - 1; every slot).
void set_bound(float bound, output Nearest nearest)
{{
    nearest.value_0 = bound;
    nearest.value_1 = bound;
    nearest.value_2 = bound;
    nearest.value_3 = bound;
}}
"""


def _move_slot(d: int, src: int, dst: int, indent: str) -> str:
    fields = ["value", "level"] + [f"cell_{a}" for a in AXES[:d]]
    return "\n".join(f"{indent}nearest.{f}_{dst} = nearest.{f}_{src};" for f in fields)


def _set_slot(d: int, slot: int, indent: str) -> str:
    return "\n".join([f"{indent}nearest.value_{slot} = value;", f"{indent}nearest.level_{slot} = level;"]
                     + [f"{indent}nearest.cell_{a}_{slot} = cell_{a};" for a in AXES[:d]])


def _insert(d: int) -> str:
    """Insertion into the n best, unrolled over the 4 slots (n folds when constant)."""
    steps = []
    for slot in (3, 2, 1):
        steps.append(f"""\
    if (n > {slot}) {{
        if (value >= nearest.value_{slot - 1}) {{
{_set_slot(d, slot, "            ")}
            return;
        }}
{_move_slot(d, slot - 1, slot, "        ")}
    }}""")
    same = " || ".join(
        f"(n > {k} && nearest.level_{k} == level && "
        + _axes(d, lambda a, k=k: f"nearest.cell_{a}_{k} == cell_{a}", " && ") + ")"
        for k in range(4))
    return f"""
// Whether leaf (cell, level) is among the n best already (a coarse leaf of the adaptive
// grid is reached through several neighbors).
int is_nearest_{d}d(int n, Nearest nearest, {_params(d, "int", "cell_")}, int level)
{{
    return {same};
}}

// Insert a point whose value is below the n-th best; equal values keep their order.
void insert_{d}d(int n, float value, {_params(d, "int", "cell_")}, int level, output Nearest nearest)
{{
{chr(10).join(steps)}
{_set_slot(d, 0, "    ")}
}}
"""


def _metric(d: int) -> str:
    terms = lambda fmt: " + ".join(fmt.format(a) for a in AXES[:d])  # noqa: E731
    return f"""
// Distances are compared as "metric values": squared for Euclidean, sum |x|^p for Minkowski.
float metric_value_{d}d(CellularSettings settings, {_params(d, "float", "delta_")})
{{
    if (settings.metric == METRIC_MANHATTAN)
        return {terms("abs(delta_{})")};
    if (settings.metric == METRIC_CHEBYCHEV)
        return {_nested("max", [f"abs(delta_{a})" for a in AXES[:d]])};
    if (settings.metric == METRIC_MINKOWSKI)
        return {terms("pow(abs(delta_{}), settings.exponent)")};
    return {terms("delta_{0} * delta_{0}")};
}}

// metric_value_{d}d of per-axis terms (metric_term of each delta), summed in its order.
float combine_terms_{d}d(CellularSettings settings, {_params(d, "float", "term_")})
{{
    if (settings.metric == METRIC_CHEBYCHEV)
        return {_nested("max", [f"term_{a}" for a in AXES[:d]])};
    return {terms("term_{}")};
}}
"""


# Initial values of a Nearest, in its fields' order.
NEAREST_INIT = ", ".join(["BIG"] * 4 + ["-1"] * 4 + ["0"] * 16 + ["1"] + ["-1"] + ["0"] * 4
                         + ["0.0"] * 4 + ["0.0", "0.0", "BIG", "0.0"]
                         + ["color(0.0)", "point(0.0)", "0.0", "0.0"])


def _position_outputs(d: int, name: str = "point") -> str:
    """position and position_w of a point (1D: on W, Position (0, 0, 0), as Blender's)."""
    if d == 1:
        return f"position = point(0.0, 0.0, 0.0);\n    position_w = {name}_x;"
    xyz = [f"{name}_{a}" for a in AXES[:min(d, 3)]] + ["0.0"] * (3 - min(d, 3))
    return (f"position = point({', '.join(xyz)});\n"
            f"    position_w = {name + '_w' if d == 4 else '0.0'};")


def _blender_smooth_f1(d: int) -> str:
    """Blender's voronoi_smooth_f1 replayed (node_voronoi.h of 5.3 and 4.5 alike)."""
    loops, indent = [], "    "
    for a in reversed(AXES[:d]):  # Blender's loop order: the first axis fastest
        loops.append(f"{indent}for (int offset_{a} = -2; offset_{a} <= 2; offset_{a}++) {{")
        indent += "    "
    closes = "\n".join("    " * (d - k) + "}" for k in range(d))
    i = indent
    return f"""
// Smooth F1 under a Blender hash on the uniform grid: Blender's own fold, replayed. The 5^{d}
// window in its loop order (axis x fastest); smoothDistance from 0, h = 1 for the first
// point, then smoothstep(0, 1, 1/2 + (smoothDistance - distance) / (2 smoothness)); the
// correction smoothness h (1 - h), divided by 1 + 3 smoothness for the Color and the
// position. Blender's smoothness is Smoothness / 2. Random mixes like the Color.
void blender_smooth_f1_{d}d(CellularSettings settings, {_params(d, "float", "coord_")},
                           output float distance, output color cell_color, output point position,
                           output float position_w, output float random)
{{
{_axes(d, lambda a: f"    int cell_{a} = int(floor(coord_{a}));")}
{_axes(d, lambda a: f"    float local_{a} = coord_{a} - float(cell_{a});")}
    float smoothness = settings.smoothness;  // Smoothness / 2 already
    float smooth_distance = 0.0;
    color smooth_color = color(0.0, 0.0, 0.0);
{_axes(d, lambda a: f"    float smooth_{a} = 0.0;")}
    float smooth_random = 0.0;
    float h = -1.0;
{chr(10).join(loops)}
{i}float fraction_x, fraction_y, fraction_z, fraction_w;
{i}{_axes(d, lambda a: f"int key_{a} = cell_{a} + offset_{a};", " ")}
{i}color point_color;
{i}blender_point_color_{d}d(settings.hash, {_names(d, "key_")}, settings.seed,
{i}                        fraction_x, fraction_y, fraction_z, fraction_w, point_color);
{_axes(d, lambda a: f"{i}float point_{a} = float(offset_{a}) + jitter(settings, fraction_{a});")}
{i}float point_distance = {"abs(point_x - local_x)" if d == 1 else f"metric_distance(settings, metric_value_{d}d(settings, " + _axes(d, lambda a: f"point_{a} - local_{a}", ", ") + "))"};
{i}h = h == -1.0 ? 1.0 : smoothstep(0.0, 1.0, 0.5 + 0.5 * (smooth_distance - point_distance) / smoothness);
{i}float correction = smoothness * h * (1.0 - h);
{i}smooth_distance = mix(smooth_distance, point_distance, h) - correction;
{i}correction /= 1.0 + 3.0 * smoothness;
{i}smooth_color = mix(smooth_color, point_color, h) - correction;
{_axes(d, lambda a: f"{i}smooth_{a} = mix(smooth_{a}, point_{a}, h) - correction;")}
{i}smooth_random = mix(smooth_random, pcg_random_{d}d({_names(d, "key_")}, 0, settings.seed), h) - correction;
{closes}
    distance = smooth_distance;
    cell_color = smooth_color;
    random = smooth_random;
{_axes(d, lambda a: f"    float smooth_point_{a} = float(cell_{a}) + smooth_{a};  // cells: the shader divides by Scale")}
    {_position_outputs(d, "smooth_point")}
}}
"""


def _radius_functions(d: int) -> str:
    """The fixed-radius pass of Smooth F1 and Distance to Edge, and Blender's Smooth F1."""
    cell_params = _params(d, "int", "cell_")
    cells = _names(d, "cell_")
    ring_corner = "" if d == 1 else \
        " && !(" + _axes(d, lambda a: f"abs(offset_{a}) == 2", " && ") + ")"
    return f"""{_second_pass(d)}
// The cell at level `target` that holds the feature point of leaf (cell, level), whose
// point is at `jitter` in it.
void point_cell_{d}d({cell_params}, int level, {_params(d, "float", "jitter_")}, int target,
                    {_params(d, "output int", "out_")})
{{
    if (level >= target) {{
{_axes(d, lambda a: f"        out_{a} = cell_{a} >> (level - target);")}
        return;
    }}
    float steps = float(1 << (target - level));
{_axes(d, lambda a: f"    out_{a} = (cell_{a} << (target - level)) + int(floor(jitter_{a} * steps));")}
}}

// Whether a cell at the query's leaf level is the own leaf or a neighbor (not a corner).
int in_neighborhood_{d}d(Query query, {cell_params})
{{
{_axes(d, lambda a: f"    int far_{a} = abs(cell_{a} - query.leaf_{a});")}
    return {_nested("max", [f"far_{a}" for a in AXES[:d]])} <= 2{ring_corner.replace("abs(offset_", "(far_")};
}}

// The fixed-radius pass (Smooth F1, Distance to Edge) visits a point: within the bound
// (slot n - 1 holds it), not the nearest point p1.
void radius_visit_{d}d(CellularSettings settings, Query query, Walk walk, {cell_params},
                      int level, {_params(d, "float", "jitter_")}, {_params(d, "float", "delta_")},
                      float value, color cell_color, float random, output Nearest nearest)
{{
    if (value >= nth_value(settings.n, nearest))
        return;
    if (level == nearest.p1_level && {_axes(d, lambda a: f"cell_{a} == nearest.p1_cell_{a}", " && ")})
        return;
    if (settings.feature == FEATURE_DISTANCE_TO_EDGE) {{
        float separation = {_axes(d, lambda a: f"(delta_{a} - nearest.p1_delta_{a}) * (delta_{a} - nearest.p1_delta_{a})", " + ")};
        if (separation <= settings.edge_separation)
            return;
        // |q - p_i|^2 - |q - p1|^2 from the same float values: never below 0
        float edge = max(value - nearest.value_p1, 0.0) / (2.0 * sqrt(separation));
        if (edge < nearest.edge) {{
            nearest.edge = edge;
            float bound = nearest.f1 + 2.0 * edge;  // no farther point can beat E
            set_bound(bound * bound, nearest);
        }}
        return;
    }}
    // Smooth F1: a coarse leaf of the adaptive grid counts once, through the cell that
    // holds its point: in the neighborhood only through that cell (walk.via: the
    // neighbor that reached it), in the rings only if that cell is outside it.
    if (settings.depth > 0 && (walk.phase == WALK_RINGS || level < query.level)) {{
        int {_names(d, "home_")};
        point_cell_{d}d({cells}, level, {_names(d, "jitter_")}, query.level, {_names(d, "home_")});
        if (walk.phase == WALK_RINGS ? in_neighborhood_{d}d(query, {_names(d, "home_")})
            : ({_axes(d, lambda a: f"home_{a} != walk.via_{a}", " || ")}))
            return;
    }}
    float t = (metric_distance(settings, value) - nearest.f1) / settings.smoothness;
    float weight = max(0.0, 1.0 - t);
    weight *= weight;
    float size = level_size(level);
{_axes(d, lambda a: f"    float point_{a} = (float(cell_{a}) + jitter_{a}) * size;")}
    point position;
    float position_w;
    {_position_outputs(d)}
    nearest.weight += weight;
    nearest.color_sum += weight * cell_color;
    nearest.position_sum += weight * position;
    nearest.w_sum += weight * position_w;
    nearest.random_sum += weight * random;
}}

{_blender_smooth_f1(d)}"""


def _second_pass(d: int) -> str:
    cell_params = _params(d, "int", "cell_")
    return f"""// Set up the second pass after the n nearest (docs/features.md): keep p1 (leaf (cell,
// level), its point at jitter in it: the outputs' hashes, computed already), then either a
// query centred at p1 (N-Sphere Radius: home, local) or a fixed bound (Smooth F1: F1 + s;
// Distance to Edge: d1 + 2 E, shrinking as E does, from no bound until a point is seen).
void second_pass_{d}d(CellularSettings settings, Query query, {cell_params}, int level,
                     {_params(d, "float", "jitter_")}, output Nearest nearest,
                     {_params(d, "output int", "home_")}, {_params(d, "output float", "local_")})
{{
    nearest.pass = 2;
{_axes(d, lambda a: f"    nearest.p1_cell_{a} = cell_{a};")}
    nearest.p1_level = level;
    float size = level_size(level);
    if (settings.two_pass == TWO_PASS_QUERY) {{
{_axes(d, lambda a: f"        home_{a} = cell_{a} >> level;")}
{_axes(d, lambda a: f"        local_{a} = min((float(cell_{a} - (home_{a} << level)) + jitter_{a}) * size, LOCAL_MAX);")}
        set_bound(BIG, nearest);
        nearest.level_0 = -1;
        nearest.level_1 = -1;
        return;
    }}
{_axes(d, lambda a: f"    nearest.p1_delta_{a} = level0_offset(cell_{a}, query.cell_{a}, level, jitter_{a}, size, query.local_{a});")}
    if (settings.feature == FEATURE_DISTANCE_TO_EDGE) {{
        nearest.f1 = sqrt(nearest.value_0);
        nearest.value_p1 = nearest.value_0;
        nearest.edge = BIG;
        set_bound(BIG, nearest);
    }} else {{  // Smooth F1: p1 (weight 1) joins the sums at the end
        nearest.f1 = metric_distance(settings, nearest.value_0);
        set_bound(chebyshev_bound(settings, nearest.f1 + settings.smoothness), nearest);
    }}
}}

"""


def _local_coordinates(d: int) -> str:
    """The query's level-0 cell (home) and its place in it (local), in [0, 1) on every axis."""
    return "\n".join([
        "    // x - floor(x) is 1.0 in float32 for -2^-25 < x < 0: kept below 1, as the cell needs",
        _axes(d, lambda a: f"    int home_{a} = int(floor(coord_{a}));"),
        _axes(d, lambda a: f"    float local_{a} = min(coord_{a} - float(home_{a}), LOCAL_MAX);")])


def _cellular_function(d: int, core: bool) -> str:
    """cellular_{d}d: the query's n nearest points and the outputs (of one octave)."""
    nearest_init = NEAREST_INIT
    cells = _names(d, "cell_")
    if core:
        return f"""
void cellular_{d}d(CellularSettings settings, {_params(d, "float", "coord_")},
                  output float distance, output color cell_color, output point position,
                  output float position_w, output float random, output float radius)
{{
{_local_coordinates(d)}
    Nearest nearest = {{ {nearest_init} }};
    Query query = prepare_query_{d}d(settings, {_names(d, "home_")}, {_names(d, "local_")});
    search_{d}d(settings, query, nearest);
    // the reported leaf's outputs: slot n - 1 (p1 for F2-F1)
    int n = settings.feature == FEATURE_F2_F1 ? 1 : settings.n;
{_axes(d, lambda a: f"    int cell_{a} = n == 1 ? nearest.cell_{a}_0 : (n == 2 ? nearest.cell_{a}_1 : (n == 3 ? nearest.cell_{a}_2 : nearest.cell_{a}_3));")}
    int level = n == 1 ? nearest.level_0 : (n == 2 ? nearest.level_1 : (n == 3 ? nearest.level_2 : nearest.level_3));
    float {_names(d, "jitter_")};
    leaf_attributes_{d}d(settings, {cells}, level, {_names(d, "jitter_")}, cell_color, position, position_w, random);
    radius = 0.0;
    if (settings.feature == FEATURE_F2_F1)
        distance = metric_distance(settings, nearest.value_1) - metric_distance(settings, nearest.value_0);
    else
        distance = metric_distance(settings, nth_value(settings.n, nearest));
}}
"""
    return f"""void cellular_{d}d(CellularSettings settings, {_params(d, "float", "coord_")},
                  output float distance, output color cell_color, output point position,
                  output float position_w, output float random, output float radius)
{{
    // (Smoothness 0: F1, as Blender's node; our second pass is off then too)
    if (settings.feature == FEATURE_SMOOTH_F1 && settings.depth == 0 && settings.smoothness > 0.0
        && (settings.hash == HASH_BLENDER_5 || settings.hash == HASH_BLENDER_4)) {{
        blender_smooth_f1_{d}d(settings, {_names(d, "coord_")}, distance, cell_color, position, position_w, random);
        radius = 0.0;
        return;
    }}
{_local_coordinates(d)}
    Nearest nearest = {{ {nearest_init} }};
    int {cells}, level;
    float {_names(d, "jitter_")};
    // the first pass, then the second (if the feature has one) through the same calls; the
    // reported leaf's outputs after the first (slot n - 1; p1, slot 0, for a second pass):
    // one hash site for them and for p1's point (if/else, no code after a break: a
    // constant TWO_PASS_NONE folds the rest away)
    while (1) {{
        Query query = prepare_query_{d}d(settings, {_names(d, "home_")}, {_names(d, "local_")});
        search_{d}d(settings, query, nearest);
        if (nearest.pass == 1) {{
            int n = settings.two_pass != TWO_PASS_NONE || settings.feature == FEATURE_F2_F1 ? 1 : settings.n;
{_axes(d, lambda a: f"            cell_{a} = n == 1 ? nearest.cell_{a}_0 : (n == 2 ? nearest.cell_{a}_1 : (n == 3 ? nearest.cell_{a}_2 : nearest.cell_{a}_3));")}
            level = n == 1 ? nearest.level_0 : (n == 2 ? nearest.level_1 : (n == 3 ? nearest.level_2 : nearest.level_3));
            leaf_attributes_{d}d(settings, {cells}, level, {_names(d, "jitter_")}, cell_color, position, position_w, random);
        }}
        if (settings.two_pass != TWO_PASS_NONE && nearest.pass == 1)
            second_pass_{d}d(settings, query, {cells}, level, {_names(d, "jitter_")}, nearest,
                             {_names(d, "home_")}, {_names(d, "local_")});
        else
            break;
    }}
    radius = 0.0;
    int n = settings.n;
    if (settings.two_pass != TWO_PASS_NONE) {{
        if (settings.feature == FEATURE_DISTANCE_TO_EDGE)
            distance = nearest.edge;
        else if (settings.feature == FEATURE_N_SPHERE_RADIUS) {{
            // the second query's nearest is p1 itself: the next one is the other point
            int is_p1 = nearest.level_0 == nearest.p1_level && {_axes(d, lambda a: f"nearest.cell_{a}_0 == nearest.p1_cell_{a}", " && ")};
            radius = sqrt(is_p1 ? nearest.value_1 : nearest.value_0) / 2.0;
            distance = 0.0;
        }} else
            distance = nearest.f1 - settings.smoothness / 4.0 * nearest.weight;
    }} else if (settings.feature == FEATURE_F2_F1) {{
        distance = metric_distance(settings, nearest.value_1) - metric_distance(settings, nearest.value_0);
    }} else {{
        distance = metric_distance(settings, nth_value(n, nearest));
    }}
    if (settings.two_pass == TWO_PASS_RADIUS && settings.feature == FEATURE_SMOOTH_F1) {{
        // weighted means: p1 with weight 1, every other point with k(t)
        float total = nearest.weight + 1.0;
        cell_color = (nearest.color_sum + cell_color) / total;
        position = (nearest.position_sum + position) / total;
        position_w = (nearest.w_sum + position_w) / total;
        random = (nearest.random_sum + random) / total;
    }}
}}
"""

def _dimension_osl(d: int, core: bool = False, uniform: bool = False) -> str:
    """The functions of dimension d; `core`: only F1-F4 and F2-F1 (no second pass);
    `uniform` (with core): the uniform grid in the optimal order, without the exactness
    rings (for the settings of shader_variants.rings_unneeded only)."""
    nearest_init = NEAREST_INIT
    T = tables(d)
    n_children = 1 << d
    words = _child_words(d)
    cell_params = _params(d, "int", "cell_")
    cells = _names(d, "cell_")
    leaf_cells = _axes(d, lambda a: f"query.leaf_{a}", ", ")
    # a neighbor is tested by its per-axis gap terms: summed, or the largest for Chebyshev
    gap_terms = [f"gap_term(offset_{a}, query.gap_minus2_{a}, query.gap_minus1_{a}, "
                 f"query.gap_plus1_{a}, query.gap_plus2_{a})" for a in AXES[:d]]
    ring_block = " * ".join(["side"] * d)
    ring_strides = {a: "walk.index" + (f" / {' / '.join(['side'] * i)}" if i else "")
                    for i, a in enumerate(AXES[:d])}
    # Metric value below which nothing outside the neighborhood is: a point there is in a
    # slab at offset +-3 along some axis (at least 2 + min(u, 1 - u) cells away on it), or in
    # a far corner cell (offsets +-2 on every axis: at least 1 + min(u, 1 - u) on each). 1D:
    # all of -2..2 is in it, no corners.
    slabs = f"axis_value(settings, (2.5 - {_nested('max', [f'half_{a}' for a in AXES[:d]])}) * size)"
    corners = f"combine_terms_{d}d(settings, {_names(d, 'ring2_')})"
    outside = slabs if d == 1 else f"min({corners},\n        {slabs})"
    # (not the uniform variant: it has neither rings nor Worley's order)
    ring_bounds = "" if uniform else (
        _axes(d, lambda a: f"    float ring2_{a} = min(query.gap_minus2_{a}, query.gap_plus2_{a});  // ring 2's gap along {a}") + "\n"
        f"    query.ring2_gap = {_nested('min', [f'ring2_{a}' for a in AXES[:d]])};\n"
        f"    query.outside = {outside};\n")
    ring_corner = "" if d == 1 else \
        " && !(" + _axes(d, lambda a: f"abs(offset_{a}) == 2", " && ") + ")"
    if core:
        visit_hashes = (f"    leaf_hashes_{d}d(settings, {cells}, level, 0, 1, {_names(d, 'jitter_')}, "
                        "cell_color, random);")
        radius_branch = ""
    else:
        visit_hashes = f"""\
    // the point's hash, and (Smooth F1's second pass) the colour and random value: one site
    int smooth_pass = settings.two_pass == TWO_PASS_RADIUS && settings.feature == FEATURE_SMOOTH_F1
        && nearest.pass == 2;
    leaf_hashes_{d}d(settings, {cells}, level, 0, smooth_pass ? 3 : 1, {_names(d, "jitter_")}, cell_color, random);"""
        radius_branch = f"""\
    if (settings.two_pass == TWO_PASS_RADIUS && nearest.pass == 2) {{
        radius_visit_{d}d(settings, query, walk, {cells}, level, {_names(d, "jitter_")},
                         {_names(d, "delta_")}, value, cell_color, random, nearest);
        return;
    }}
"""
    if d in REGION_TABLE_DIMENSIONS:
        optimal_entry = f"region_order_{d}d(query.row + walk.position)"
        decode = _axes(d, lambda a: f"        int offset_{a} = ({_shifted('entry', OFFSET_BITS * AXES.index(a))} & OFFSET_MASK) - OFFSET_BIAS;")
        rank_code = _weighted([(f"query.rank_{a}", d ** i) for i, a in enumerate(AXES[:d - 1])]) or "0"
        sign_bits = _weighted([(f"query.flip_{a}", 1 << i) for i, a in enumerate(AXES[:d])])
        frame = (f"    int rank_code = {rank_code};\n"
                 f"    query.row = (rank_code * {1 << d} + {sign_bits}) * NEIGHBORS_{d}D;")
    else:
        optimal_entry = f"order_{d}d(walk.position)"
        decode = _axes(d, lambda a: f"        int offset_{a} = query.sign_{a} * (((entry >> query.shift_{a}) & OFFSET_MASK) - OFFSET_BIAS);")
        optimal_frame = "\n".join([
            _axes(d, lambda a: f"        query.shift_{a} = {OFFSET_BITS} * query.rank_{a};"),
            _axes(d, lambda a: f"        query.sign_{a} = query.flip_{a} ? -1 : 1;")])
        frame = optimal_frame.replace("\n        ", "\n    ")[4:] if uniform else f"""\
    if (settings.traversal == TRAVERSAL_WORLEY) {{  // Worley's table holds real offsets
{_axes(d, lambda a: f"        query.shift_{a} = {OFFSET_BITS * AXES.index(a)};")}
{_axes(d, lambda a: f"        query.sign_{a} = 1;")}
    }} else {{
{optimal_frame}
    }}"""
    coarse_leaf_test = f"""\
    if (settings.depth > 0 && is_nearest_{d}d(settings.n, nearest, {cells}, level))
        return;
"""
    leaf_descent = f"""\
    while (level < settings.depth && splits_{d}d(settings, {leaf_cells}, level)) {{
        level += 1;
{_axes(d, lambda a: f"        query.leaf_{a} = (cell_{a} << level) + int(floor(local_{a} * float(1 << level)));")}
    }}
"""
    walk_uniform = f"""// The next cell to visit (uniform grid, optimal order): the own cell, then the radius-2
// neighborhood until F_n is within the next primary neighbor's threshold. No exactness
// rings: for this variant's settings F_n never exceeds the distance to the cells outside
// the neighborhood (shader_variants.rings_unneeded). 0 when done.
int next_leaf_{d}d(CellularSettings settings, Query query, Nearest nearest, output Walk walk,
                  {_params(d, "output int", "cell_")}, output int level)
{{
    level = 0;
    if (walk.phase == WALK_OWN_LEAF) {{
        walk.phase = WALK_NEIGHBORHOOD;
{_axes(d, lambda a: f"        cell_{a} = query.leaf_{a};")}
        return 1;
    }}
    if (walk.position >= NEIGHBORS_{d}D)
        return 0;
    int entry = {optimal_entry};
    walk.position += 1;
{decode.replace(chr(10) + "        ", chr(10) + "    ")[4:]}
    if ((entry & PRIMARY_FLAG)
        && nth_value(settings.n, nearest) <= neighbor_gap_{d}d(settings, query, {_names(d, "offset_")})) {{
        walk.position = NEIGHBORS_{d}D;  // no later neighbor can be nearer
        return 0;
    }}
{_axes(d, lambda a: f"    cell_{a} = query.leaf_{a} + offset_{a};")}
    return 1;
}}

"""
    common = f"""
// ---- {d}D ---------------------------------------------------------------------------
{_metric(d)}{_insert(d)}
// The hashes of leaf (cell, level), from `first` on: its point's position in the cell
// ([0, 1) per axis), its colour, its random value. One cell_hash call in a loop: OSL
// inlines every call, and each holds every hash.
void leaf_hashes_{d}d(CellularSettings settings, {cell_params}, int level, int first, int last,
                     {_params(d, "output float", "jitter_")}, output color cell_color,
                     output float random)
{{
    for (int k = first; k < last; k++) {{
        int salt = k == 0 ? SALT_POINT : (k == 1 ? SALT_COLOR : SALT_RANDOM);
        float fraction_x, fraction_y, fraction_z, fraction_w;
        cell_fractions_{d}d(settings.hash, {cells}, level, settings.seed, salt,
                           fraction_x, fraction_y, fraction_z, fraction_w);
        if (k == 0) {{
{_axes(d, lambda a: f"            jitter_{a} = jitter(settings, fraction_{a});")}
        }} else if (k == 1)
            cell_color = color(fraction_x, fraction_y, fraction_z);
        else
            random = fraction_x;
    }}
}}

// Colour, feature point (cells of the octave), W and random value of leaf (cell, level).
void leaf_attributes_{d}d(CellularSettings settings, {cell_params}, int level,
                         {_params(d, "output float", "jitter_")}, output color cell_color,
                         output point position, output float position_w, output float random)
{{
    leaf_hashes_{d}d(settings, {cells}, level, 0, 3, {_names(d, "jitter_")}, cell_color, random);
    float size = level_size(level);
{_axes(d, lambda a: f"    float point_{a} = (float(cell_{a}) + jitter_{a}) * size;")}
    {_position_outputs(d)}
}}

// Position of the feature point of leaf (cell, level) in its cell, [0, 1) per axis.
void point_jitter_{d}d(CellularSettings settings, {cell_params}, int level,
                      {_params(d, "output float", "jitter_")})
{{
    float fraction_x, fraction_y, fraction_z, fraction_w;
    cell_fractions_{d}d(settings.hash, {cells}, level, settings.seed, SALT_POINT,
                       fraction_x, fraction_y, fraction_z, fraction_w);
{_axes(d, lambda a: f"    jitter_{a} = jitter(settings, fraction_{a});")}
}}

{'' if core else _radius_functions(d)}
"""
    adaptive_tests = f"""// Metric value of the distance from the query to the box of cell (cell, level).
float box_value_{d}d(CellularSettings settings, Query query, {cell_params}, int level)
{{
    float size = level_size(level);
{_axes(d, lambda a: f"    float low_{a} = level0_offset(cell_{a}, query.cell_{a}, level, 0.0, size, query.local_{a});")}
    return metric_value_{d}d(settings, {_axes(d, lambda a: f"max(max(low_{a}, -low_{a} - size), 0.0)", ", ")});
}}

// The box test terms of the children of the walk's parent (box_value_{d}d's per axis).
void child_box_terms_{d}d(CellularSettings settings, Query query, output Walk walk)
{{
    int level = walk.parent_level + 1;
    float size = level_size(level);
{_axes(d, lambda a: f"    float low_{a} = level0_offset(2 * walk.parent_{a}, query.cell_{a}, level, 0.0, size, query.local_{a});")}
{_axes(d, lambda a: f"    float high_{a} = level0_offset(2 * walk.parent_{a} + 1, query.cell_{a}, level, 0.0, size, query.local_{a});")}
{_axes(d, lambda a: f"    walk.low_{a} = metric_term(settings, max(max(low_{a}, -low_{a} - size), 0.0));")}
{_axes(d, lambda a: f"    walk.high_{a} = metric_term(settings, max(max(high_{a}, -high_{a} - size), 0.0));")}
    walk.stale = 0;
}}

// Whether cell (cell, level) splits into 2^{d} children.
int splits_{d}d(CellularSettings settings, {cell_params}, int level)
{{
    if (level >= settings.depth)
        return 0;
    int hash_x, hash_y, hash_z, hash_w;
    cell_hash_{d}d(settings.split_hash, {cells}, level, settings.seed, SALT_SPLIT,
                  hash_x, hash_y, hash_z, hash_w);
    // no gradient (OSL folds the test when it is a constant): the centre's term is +-0
    float density = clamp(settings.density_offset, 0.0, 1.0);
    if (settings.density_gradient != vector(0.0)) {{
        float size = level_size(level) * settings.inv_scale;
        vector centre = vector({", ".join([f"(float(cell_{a}) + 0.5) * size" for a in AXES[:min(d, 3)]] + ["0.0"] * (3 - min(d, 3)))});
        density = clamp(settings.density_offset + dot(settings.density_gradient, centre), 0.0, 1.0);
    }}
    return float(hash_x) * UNIT < settings.split_probability * density;
}}

"""
    visit = f"""// Consider the point of leaf (cell, level).
void visit_leaf_{d}d(CellularSettings settings, Query query, Walk walk, {cell_params},
                    int level, output Nearest nearest)
{{
    float {_names(d, "jitter_")};
    color cell_color;
    float random;
{visit_hashes}
    float size = level_size(level);
{_axes(d, lambda a: f"    float delta_{a} = level0_offset(cell_{a}, query.cell_{a}, level, jitter_{a}, size, query.local_{a});")}
    float value = metric_value_{d}d(settings, {_names(d, "delta_")});
{radius_branch}    if (value >= nth_value(settings.n, nearest))
        return;
{"" if uniform else coarse_leaf_test}    insert_{d}d(settings.n, value, {cells}, level, nearest);
}}

"""
    subtrees = f"""// Child child_index of a neighbor in visiting order, as real bits (bit a: upper half along axis a):
// the neighbor's canonical depth order mapped by the query's symmetry, or the index itself
// (order_at < 0: Worley's order and the rings).
int child_bits_{d}d(Query query, int order_at, int child_index)
{{
    if (order_at < 0)
        return child_index;
    int canonical = (child_order_{d}d(order_at + (child_index >> 3)) >> (4 * (child_index & 7))) & 15;
    return {" | ".join(_shifted(f"(((canonical >> query.rank_{a}) & 1) ^ query.flip_{a})", i, left=True) for i, a in enumerate(AXES[:d]))};
}}

// Cell (cell, level) at the query's leaf level on the adaptive grid: 1 with the leaf to
// visit (the cell, or the coarser leaf that holds it; walk.via: the cell), or 0 when the
// cell splits, its subtree then set up in the walk.
int leaf_or_subtree_{d}d(CellularSettings settings, {_params(d, "output int", "cell_")},
                        output int level, int order_at, output Walk walk)
{{
    for (int coarse = 0; coarse <= level; coarse++) {{
{_axes(d, lambda a: f"        int ancestor_{a} = cell_{a} >> (level - coarse);")}
        if (!splits_{d}d(settings, {_names(d, "ancestor_")}, coarse)) {{
{_axes(d, lambda a: f"            walk.via_{a} = cell_{a};  // (Smooth F1 counts a coarse leaf once)" if a == "x" else f"            walk.via_{a} = cell_{a};")}
{_axes(d, lambda a: f"            cell_{a} = ancestor_{a};")}
            level = coarse;
            return 1;
        }}
    }}
    walk.top = 0;
    walk.stack = 0;
{_axes(d, lambda a: f"    walk.parent_{a} = cell_{a};")}
    walk.parent_level = level;
    walk.order_at = order_at;
    walk.stale = 1;
    return 0;
}}

// The next leaf of the subtree being searched, depth first, children in the neighbor's
// depth order, skipping boxes no nearer than F_n. The stack holds the next child index
// of each level in {STACK_BITS} bits. 0 when the subtree is done.
int next_subtree_leaf_{d}d(CellularSettings settings, Query query, Nearest nearest,
                          output Walk walk, {_params(d, "output int", "cell_")}, output int level)
{{
    while (walk.top >= 0) {{
        int shift = {STACK_BITS} * walk.top;
        int child_index = (walk.stack >> shift) & {(1 << STACK_BITS) - 1};
        if (child_index == {n_children}) {{  // subtree done: back to the parent
{_axes(d, lambda a: f"            walk.parent_{a} = walk.parent_{a} >> 1;")}
            walk.parent_level -= 1;
            walk.top -= 1;
            walk.stale = 1;
            continue;
        }}
        if (walk.stale) {{
            child_box_terms_{d}d(settings, query, walk);
            // no child's box is nearer than the parent's (per axis, the nearer half's term)
            if (combine_terms_{d}d(settings, {_axes(d, lambda a: f"min(walk.low_{a}, walk.high_{a})", ", ")})
                >= nth_value(settings.n, nearest)) {{
                walk.stack += ({n_children} - child_index) << shift;  // its children are done
                continue;
            }}
        }}
        walk.stack += 1 << shift;
        int bits = child_bits_{d}d(query, walk.order_at, child_index);
{_axes(d, lambda a: f"        int bit_{a} = {_shifted('bits', AXES.index(a))} & 1;")}
        if (combine_terms_{d}d(settings, {_axes(d, lambda a: f"bit_{a} ? walk.high_{a} : walk.low_{a}", ", ")})
            >= nth_value(settings.n, nearest))
            continue;
{_axes(d, lambda a: f"        int child_{a} = 2 * walk.parent_{a} + bit_{a};")}
        int child_level = walk.parent_level + 1;
        if (!splits_{d}d(settings, {_names(d, "child_")}, child_level)) {{
{_axes(d, lambda a: f"            cell_{a} = child_{a};")}
            level = child_level;
            return 1;
        }}
        walk.top += 1;
        walk.stack &= ~({(1 << STACK_BITS) - 1} << ({STACK_BITS} * walk.top));
{_axes(d, lambda a: f"        walk.parent_{a} = child_{a};")}
        walk.parent_level = child_level;
        walk.stale = 1;
    }}
    return 0;
}}

"""
    def gap_function(name: str, term: str, comment: str) -> str:
        terms = [t.replace("gap_term(", term + "(") for t in gap_terms]
        return f"""{comment}
float {name}_{d}d(CellularSettings settings, Query query, {_params(d, "int", "offset_")})
{{
    if (settings.metric == METRIC_CHEBYCHEV)
        return {_nested("max", terms)};
    return {" + ".join(terms)};
}}
"""
    gap = gap_function("neighbor_gap", "gap_term",
                       "// Metric value of the gap from the query to the neighbor at offset: Worley's test, and\n"
                       "// for a primary neighbor the optimal order's threshold (the paper's equation 3).")
    if not uniform:
        gap += "\n" + gap_function("worley_gap", "blended_gap_term",
                                   "// neighbor_gap_{d}d by blended_gap_term: Worley's order's test of every entry.".format(d=d))
    gap += "\n"
    walk_general = f"""// The next neighbor of the radius-2 neighborhood to visit, in the optimal order (stop
// before a primary neighbor once F_n is within its threshold) or in Worley's order
// (skip a neighbor once F_n is within its gap). 0 when the neighborhood is done.
int next_neighbor_{d}d(CellularSettings settings, Query query, Nearest nearest,
                      output Walk walk, {_params(d, "output int", "cell_")}, output int order_at)
{{
    int worley = settings.traversal == TRAVERSAL_WORLEY;
    while (walk.position < NEIGHBORS_{d}D) {{
        if (worley && walk.position == WORLEY_RING1_{d}D
            && nth_value(settings.n, nearest) <= query.ring2_gap) {{
            walk.position = NEIGHBORS_{d}D;  // every ring-2 cell is at least that far
            return 0;
        }}
        int entry = worley ? worley_order_{d}d(walk.position) : {optimal_entry};
        walk.position += 1;
{decode}
        if (worley || (entry & PRIMARY_FLAG)) {{
            float gap = worley ? worley_gap_{d}d(settings, query, {_names(d, "offset_")})
                : neighbor_gap_{d}d(settings, query, {_names(d, "offset_")});
            if (nth_value(settings.n, nearest) <= gap) {{
                if (worley)
                    continue;
                walk.position = NEIGHBORS_{d}D;  // no later neighbor can be nearer
                return 0;
            }}
        }}
{_axes(d, lambda a: f"        cell_{a} = query.leaf_{a} + offset_{a};")}
        order_at = worley ? -1 : {_weighted([("((entry >> NEIGHBOR_ID_SHIFT) & NEIGHBOR_ID_MASK)", words)])};
        return 1;
    }}
    return 0;
}}

// The next level-0 cell of the exactness rings whose box is nearer than F_n. The rings
// end when the ring's lower bound reaches F_n (at most settings.ring_limit). 0 when done.
int next_ring_cell_{d}d(CellularSettings settings, Query query, Nearest nearest,
                       output Walk walk, {_params(d, "output int", "cell_")})
{{
    while (walk.ring <= settings.ring_limit) {{
        int side = 2 * walk.ring + 1;
        if (walk.index == {ring_block}) {{
            walk.ring += 1;
            walk.index = 0;
            if (nth_value(settings.n, nearest) <= chebyshev_bound(settings, float(walk.ring - 1) + query.margin))
                return 0;
            continue;
        }}
{_axes(d, lambda a: f"        int offset_{a} = {ring_strides[a]} % side - walk.ring;")}
        walk.index += 1;
        if ({_nested("max", [f"abs(offset_{a})" for a in AXES[:d]])} != walk.ring)
            continue;  // inside the ring
        if (query.level == 0 && walk.ring <= 2{ring_corner})
            continue;  // visited as a neighbor ({"the whole block in 1D" if d == 1 else "all but the corners"})
{_axes(d, lambda a: f"        cell_{a} = query.cell_{a} + offset_{a};")}
        if (box_value_{d}d(settings, query, {cells}, 0) < nth_value(settings.n, nearest))
            return 1;
    }}
    return 0;
}}

// The next cell to visit: the neighborhood, then (only if F_n exceeds the distance to
// everything outside it) the rings. Its leaf level and child order come with it.
int next_cell_{d}d(CellularSettings settings, Query query, Nearest nearest, output Walk walk,
                  {_params(d, "output int", "cell_")}, output int level, output int order_at)
{{
    if (walk.phase == WALK_NEIGHBORHOOD) {{
        if (next_neighbor_{d}d(settings, query, nearest, walk, {cells}, order_at)) {{
            level = query.level;
            return 1;
        }}
        walk.phase = nth_value(settings.n, nearest) > query.outside
            ? WALK_RINGS : WALK_DONE;
    }}
    if (walk.phase == WALK_RINGS) {{
        if (next_ring_cell_{d}d(settings, query, nearest, walk, {cells})) {{
            level = 0;
            order_at = -1;
            return 1;
        }}
        walk.phase = WALK_DONE;
    }}
    return 0;
}}

// The next leaf whose point the search computes: the query's own leaf, then the cells of
// next_cell, each resolved to its leaf or searched through its subtree. 0 when done.
int next_leaf_{d}d(CellularSettings settings, Query query, Nearest nearest, output Walk walk,
                  {_params(d, "output int", "cell_")}, output int level)
{{
    if (walk.phase == WALK_OWN_LEAF) {{
        walk.phase = WALK_NEIGHBORHOOD;
{_axes(d, lambda a: f"        cell_{a} = query.leaf_{a};")}
        level = query.level;
        return 1;
    }}
    while (1) {{
        if (next_subtree_leaf_{d}d(settings, query, nearest, walk, {cells}, level))
            return 1;
        int order_at;
        if (!next_cell_{d}d(settings, query, nearest, walk, {cells}, level, order_at))
            return 0;
        if (settings.depth == 0)  // uniform grid: every cell is a leaf (OSL drops the rest)
            return 1;
        if (leaf_or_subtree_{d}d(settings, {cells}, level, order_at, walk))
            return 1;
    }}
    return 0;
}}

"""
    query_and_search = f"""// Locate the leaf of the query at `local` in level-0 cell `cell` and prepare its
// symmetry and gap terms.
Query prepare_query_{d}d(CellularSettings settings, {cell_params}, {_params(d, "float", "local_")})
{{
    Query query;
{_axes(d, lambda a: f"    query.cell_{a} = cell_{a};")}
{_axes(d, lambda a: f"    query.local_{a} = local_{a};")}
{_axes(d, lambda a: f"    query.leaf_{a} = query.cell_{a};")}
    int level = 0;
{"" if uniform else leaf_descent}    query.level = level;
    float size = level_size(level);
{_axes(d, lambda a: f"    float leaf_local_{a} = local_{a} * float(1 << level) - floor(local_{a} * float(1 << level));")}
    // canonical frame: axes by |u - 1/2| descending, ties lower axis first
{_axes(d, lambda a: f"    float half_{a} = abs(leaf_local_{a} - 0.5);")}
{_axes(d, lambda a: f"    query.rank_{a} = " + (" + ".join([f"(half_{b} >= half_{a})" for b in AXES[:AXES.index(a)]] + [f"(half_{b} > half_{a})" for b in AXES[AXES.index(a) + 1:d]]) or "0") + ";")}
{_axes(d, lambda a: f"    query.flip_{a} = leaf_local_{a} < 0.5;")}
{frame}
{_axes(d, lambda a: f"    query.gap_minus2_{a} = axis_value(settings, (1.0 + leaf_local_{a}) * size);")}
{_axes(d, lambda a: f"    query.gap_minus1_{a} = axis_value(settings, leaf_local_{a} * size);")}
{_axes(d, lambda a: f"    query.gap_plus1_{a} = axis_value(settings, (1.0 - leaf_local_{a}) * size);")}
{_axes(d, lambda a: f"    query.gap_plus2_{a} = axis_value(settings, (2.0 - leaf_local_{a}) * size);")}
{ring_bounds}    query.margin = {_nested("min", [f"min(query.local_{a}, 1.0 - query.local_{a})" for a in AXES[:d]])};
    return query;
}}

// The n nearest points to the query, or the points of a fixed-radius pass.
void search_{d}d(CellularSettings settings, Query query, output Nearest nearest)
{{
    Walk walk = {{ WALK_OWN_LEAF, 0, 0, 0, -1, 0, {", ".join(["0"] * 4)}, 0, -1, {", ".join(["0"] * 4)}, 1,
                  {", ".join(["0.0"] * 8)} }};
    int {cells}, level;
    // one visit site: OSL inlines it once (small code, quick to optimise and JIT)
    while (next_leaf_{d}d(settings, query, nearest, walk, {cells}, level))
        visit_leaf_{d}d(settings, query, walk, {cells}, level, nearest);
}}

{_cellular_function(d, core)}"""
    if uniform:
        return "".join([common, visit, gap, walk_uniform, query_and_search])
    return "".join([common, adaptive_tests, visit, subtrees, gap, walk_general, query_and_search])


# --------------------------------------------------------------------------------------
# shared parts and the shader

SHARED_FUNCTIONS = """\
// Settings after sanitising, shared by every function (like Cycles' VoronoiParams).
struct CellularSettings {
    int n;                 // how many nearest points are searched (F_n)
    int feature;           // FEATURE_* code
    int metric;            // METRIC_* code
    float exponent;        // Minkowski exponent
    int hash;              // HASH_* code
    int split_hash;        // the hash of the adaptive splits (PCG under a Blender hash)
    int traversal;         // TRAVERSAL_* code
    int depth;             // adaptive grid levels below level 0 (0: uniform grid)
    float split_probability;
    vector density_gradient;
    float density_offset;
    float randomness;
    float inv_scale;
    int seed;
    int ring_limit;        // bound of the exactness search, in level-0 rings
    int two_pass;          // TWO_PASS_*: the feature's second pass (docs/features.md)
    float smoothness;      // Smooth F1's s = clamp(Smoothness, 0, 1) / 2
    float edge_separation; // Distance to Edge ignores points this close to p1 (squared)
};

float level_size(int level) { return 1.0 / float(1 << level); }

float safe_div(float a, float b) { return b != 0.0 ? a / b : 0.0; }

// Offset along one axis from the query to (cell + fraction) * size, where cell is at
// `level` and the query at `local` in its level-0 cell: the integer part first, so it
// stays exact however far from the origin.
float level0_offset(int cell, int level0_cell, int level, float fraction, float size,
                    float local)
{
    return (float(cell - (level0_cell << level)) + fraction) * size - local;
}

// Position of a feature point in its cell from its hash fraction: ours centred in the
// cell, Blender's hashes as Blender's Voronoi places it (Randomness x fraction).
float jitter(CellularSettings settings, float fraction)
{
    if (settings.hash == HASH_BLENDER_5 || settings.hash == HASH_BLENDER_4)
        return settings.randomness * fraction;
    return 0.5 + settings.randomness * (fraction - 0.5);
}

float metric_distance(CellularSettings settings, float value)
{
    if (settings.metric == METRIC_EUCLIDEAN)
        return sqrt(value);
    if (settings.metric == METRIC_MINKOWSKI)
        return pow(value, 1.0 / settings.exponent);
    return value;
}

// Metric value below which no point at Chebyshev distance >= `distance` can be (any
// L_p >= L_inf).
float chebyshev_bound(CellularSettings settings, float distance)
{
    float clamped = max(distance, 0.0);
    if (settings.metric == METRIC_EUCLIDEAN)
        return clamped * clamped;
    if (settings.metric == METRIC_MINKOWSKI)
        return pow(clamped, settings.exponent);
    return clamped;
}

// One axis' term of metric_value_Nd, from the axis' delta.
float metric_term(CellularSettings settings, float delta)
{
    if (settings.metric == METRIC_MANHATTAN || settings.metric == METRIC_CHEBYCHEV)
        return abs(delta);
    if (settings.metric == METRIC_MINKOWSKI)
        return pow(abs(delta), settings.exponent);
    return delta * delta;
}

// One axis' term of a metric value (the Chebyshev "sum" is a max; see its callers).
float axis_value(CellularSettings settings, float gap)
{
    return chebyshev_bound(settings, gap);
}

// The gap term of a neighbor offset along one axis, from the query's four.
float gap_term(int offset, float minus2, float minus1, float plus1, float plus2)
{
    return offset == 1 ? plus1 : (offset == -1 ? minus1
        : (offset == 2 ? plus2 : (offset == -2 ? minus2 : 0.0)));
}

// gap_term by blends, for Worley's order: its 3^d - 1 tests a query made the ?: chain's
// jump table a fifth of its time; the optimal order's few stop tests run faster with
// the chain (docs/performance.md).
float blended_gap_term(int offset, float minus2, float minus1, float plus1, float plus2)
{
    float outer = float(offset == 2 || offset == -2);
    float side = offset > 0 ? mix(plus1, plus2, outer) : mix(minus1, minus2, outer);
    return offset == 0 ? 0.0 : side;
}

"""


def _literal(osl_type: str, value) -> str:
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
    return f'    {osl_type} {name} = {default}\n        [[ string help = "{help_text}"{widget} ]],'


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
    ] + [(f"NEIGHBORS_{d}D", tables(d).n_neighbors, "size of the radius-2 neighborhood" if d == 2 else "")
         for d in DIMENSIONS] + [
        (f"WORLEY_RING1_{d}D", _worley_ring1(d), "Worley's order: ring 1 first, then ring 2" if d == 1 else "")
        for d in DIMENSIONS]
    return "".join(f"#define {name} {value}" + (f"  // {why}" if why else "") + "\n"
                   for name, value, why in defines) + "\n"


# The octave loop of the shader (Blender's Fractal Voronoi arithmetic); {dispatch}: the call.
_OCTAVES = '''\
    for (int octave = 0; octave <= last_octave; octave++) {
        float coord[4];
        for (int i = 0; i < 4; i++) {
            coord[i] = query[i] * octave_scale;
            coord[i] = isfinite(coord[i]) ? clamp(coord[i], -PLACE_COORD, PLACE_COORD) : 0.0;
        }
        float octave_cells = scale * octave_scale;  // the density gradient stays in Vector space
        settings.inv_scale = octave_cells != 0.0 ? 1.0 / octave_cells : 0.0;
        float octave_distance, octave_w, octave_random;
        color octave_color;
        point octave_position;
{dispatch}
        if (zero_input) {  // last_octave is 0 (if/else, no break: a constant folds the rest)
            total_distance = octave_distance;
            cell_color = octave_color;
            position = octave_position;
            position_w = octave_w;
            total_random = octave_random;
            max_amplitude = edge ? max_distance : 1.0;
            color_amplitude = 1.0;
        } else {
            // Blender's position / octave scale (0 where the scale is 0: Lacunarity 0)
            point scaled_position = octave_scale != 0.0 ? octave_position / octave_scale : point(0.0);
            float scaled_w = safe_div(octave_w, octave_scale);
            float scaled_distance = safe_div(octave_distance, octave_scale);
            float scaled_max = safe_div(max_distance, octave_scale);
            if (octave <= detail) {
                if (edge) {
                    max_amplitude = mix(max_amplitude, scaled_max, amplitude);
                    total_distance = mix(total_distance, min(total_distance, scaled_distance), amplitude);
                } else {
                    max_amplitude += amplitude;
                    total_distance += octave_distance * amplitude;
                }
                color_amplitude += amplitude;
                cell_color += octave_color * amplitude;
                total_random += octave_random * amplitude;
                position = mix(position, scaled_position, amplitude);
                position_w = mix(position_w, scaled_w, amplitude);
                octave_scale *= lacunarity;
                amplitude *= roughness;
            } else {
                float remainder = detail - floor(detail);  // the fractional last octave
                if (edge) {
                    float lerp_amplitude = mix(max_amplitude, scaled_max, amplitude);
                    max_amplitude = mix(max_amplitude, lerp_amplitude, remainder);
                    float lerp_distance = mix(total_distance, min(total_distance, scaled_distance), amplitude);
                    total_distance = mix(total_distance, min(total_distance, lerp_distance), remainder);
                } else {
                    max_amplitude = mix(max_amplitude, max_amplitude + amplitude, remainder);
                    total_distance = mix(total_distance, total_distance + octave_distance * amplitude, remainder);
                }
                color_amplitude = mix(color_amplitude, color_amplitude + amplitude, remainder);
                cell_color = mix(cell_color, cell_color + octave_color * amplitude, remainder);
                total_random = mix(total_random, total_random + octave_random * amplitude, remainder);
                position = mix(position, mix(position, scaled_position, amplitude), remainder);
                position_w = mix(position_w, mix(position_w, scaled_w, amplitude), remainder);
            }
        }
    }
'''.replace("PLACE_COORD", f"{COORD_LIMIT:.1f}")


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


def _shader(variant: ShaderVariant = FULL) -> str:
    v = {value.parameter: value for value in vocab.VALUE_INPUTS}
    m = vocab.MENU_BY_PARAMETER
    declarations = "\n".join(_parameter_declaration(name) for name in vocab.SHADER_INPUTS)
    outputs = "\n".join(
        f"    output {o.osl_type} {o.parameter} = {_literal(o.osl_type, (0, 0, 0)) if o.osl_type != 'float' else '0.0'}"
        + ("," if k + 1 < len(vocab.OUTPUTS) else ")")
        for k, o in enumerate(vocab.OUTPUTS))
    gradient = v["DensityGradient"]
    if len(variant.dimensions) == 1:
        dims_code = f"DIMENSIONS_{variant.dimensions[0]}D;  // this variant's only dimension"
    else:
        dims_code = _menu_code(m["Dimensions"]) + ";"
    octave_outputs = "octave_distance, octave_color, octave_position, octave_w, octave_random"
    if variant.core:
        octaves = f"""\
    // One octave (this variant computes Detail 0 alone), as the full shader's first
    float coord[4];
    for (int i = 0; i < 4; i++)
        coord[i] = isfinite(query[i]) ? clamp(query[i], -{COORD_LIMIT:.1f}, {COORD_LIMIT:.1f}) : 0.0;
    settings.inv_scale = scale != 0.0 ? 1.0 / scale : 0.0;
{_dispatch(variant.dimensions, "    ", "total_distance, cell_color, position, position_w, total_random")}
    max_amplitude = 1.0;
    color_amplitude = 1.0;"""
    else:
        octaves = _OCTAVES.replace("{dispatch}", _dispatch(variant.dimensions, "        ", octave_outputs))
    return f"""
shader {variant.shader}(
{declarations}
{outputs}
{{
    // Settings outside their range: the rules of addon/vocabulary.py.
    CellularSettings settings;
    settings.feature = {_menu_code(m["Feature"])};
    int feature = settings.feature;
    int edge = feature == FEATURE_DISTANCE_TO_EDGE;
    int two_points = feature == FEATURE_F2_F1 || edge || feature == FEATURE_N_SPHERE_RADIUS;
    settings.n = two_points ? 2 : (feature == FEATURE_SMOOTH_F1 ? 1 : feature + 1);
    settings.metric = (edge || feature == FEATURE_N_SPHERE_RADIUS) ? METRIC_EUCLIDEAN
        : {_menu_code(m["Metric"])};
    settings.exponent = {_value_code(v["Exponent"])};
    settings.hash = {_menu_code(m["Hash"])};
    settings.split_hash = settings.hash == HASH_BLENDER_5 || settings.hash == HASH_BLENDER_4
        ? HASH_PCG : settings.hash;
    settings.traversal = {_menu_code(m["Traversal"])};
    int grid = {_menu_code(m["Grid"])};
    settings.depth = grid == GRID_ADAPTIVE ? {_value_code(v["MaxDepth"])} : 0;
    settings.split_probability = {_value_code(v["SplitProbability"])};
    settings.density_gradient = DensityGradient;
    for (int i = 0; i < 3; i++)
        if (!isfinite(settings.density_gradient[i]))
            settings.density_gradient[i] = {_literal("float", gradient.if_not_finite)};
    settings.density_offset = {_value_code(v["DensityOffset"])};
    settings.randomness = {_value_code(v["Randomness"])};
    float scale = {_value_code(v["Scale"])};
    settings.seed = Seed;
    settings.smoothness = ({_value_code(v["Smoothness"])}) / 2.0;
    settings.two_pass = (edge || (feature == FEATURE_SMOOTH_F1 && settings.smoothness > 0.0))
        ? TWO_PASS_RADIUS : (feature == FEATURE_N_SPHERE_RADIUS ? TWO_PASS_QUERY : TWO_PASS_NONE);
    int blender_hash = settings.hash == HASH_BLENDER_5 || settings.hash == HASH_BLENDER_4;
    settings.edge_separation = blender_hash ? BLENDER_EDGE_SEPARATION : 0.0;
    int dims = {dims_code}
    if (dims == DIMENSIONS_1D && !(edge || feature == FEATURE_N_SPHERE_RADIUS))
        settings.metric = METRIC_MANHATTAN;  // one axis: every metric is |dx| (Manhattan's value is exact)
    float bound_exponent = settings.metric == METRIC_EUCLIDEAN ? 2.0
        : (settings.metric == METRIC_MANHATTAN ? 1.0
           : (settings.metric == METRIC_CHEBYCHEV ? 1e30 : settings.exponent));
    settings.ring_limit = int(floor(2.0 * pow(float(dims), 1.0 / bound_exponent))) + 2;

    // Octaves (Detail, Roughness, Lacunarity, Normalize) combined as Blender's Fractal
    // Voronoi (docs/features.md#octaves); N-Sphere Radius has none.
    float detail = {_value_code(v["Detail"])};
    float roughness = {_value_code(v["Roughness"])};
    float lacunarity = {_value_code(v["Lacunarity"])};
    int zero_input = detail == 0.0 || roughness == 0.0 || feature == FEATURE_N_SPHERE_RADIUS;
    int last_octave = zero_input ? 0 : int(ceil(detail));
    float half = 0.5 + 0.5 * settings.randomness;
    float max_distance = edge ? half : metric_distance(settings,
        settings.metric == METRIC_CHEBYCHEV ? half : float(dims) * chebyshev_bound(settings, half))
        * (feature == FEATURE_F2 ? 2.0 : (feature == FEATURE_F3 ? 3.0 : (feature == FEATURE_F4 ? 4.0 : 1.0)));

    point coords = Vector;
    if (!isconnected(Vector))
        getattribute("geom:generated", coords);
    float query[4];
    for (int i = 0; i < 4; i++)
        query[i] = (i < 3 ? coords[i] : W) * scale;
    float amplitude = 1.0;
    float max_amplitude = edge ? max_distance : 0.0;
    float color_amplitude = 0.0;
    float octave_scale = 1.0;
    float total_distance = edge ? 8.0 : 0.0;
    color cell_color = color(0.0);
    point position = point(0.0);
    float position_w = 0.0;
    float total_random = 0.0;
{octaves}
    if ({_value_code(v["Normalize"])}) {{
        // (safe: Lacunarity 0 with Roughness 1 takes Distance to Edge's amplitude to 0)
        total_distance = safe_div(total_distance, edge ? max_amplitude : max_amplitude * max_distance);
        cell_color /= color_amplitude;
        total_random /= color_amplitude;
    }}
    Distance = feature == FEATURE_N_SPHERE_RADIUS ? 0.0 : total_distance;
    Color = cell_color;
    Position = scale != 0.0 ? position / scale : point(0.0);  // Blender's safe_divide
    OutW = safe_div(position_w, scale);
    Random = total_random;
    if (blender_hash && (edge || feature == FEATURE_N_SPHERE_RADIUS)) {{
        // Blender sets only Distance or Radius: the others keep their defaults
        Color = color(0.0);
        Position = P;
        OutW = 0.0;
        Random = 0.0;
    }}
}}
"""


def header(source_files, variant: ShaderVariant = FULL) -> str:
    dims = [d for d in DIMENSIONS if d in variant.dimensions]
    if variant == FULL:
        what = "F1-F4 on a uniform or adaptive grid in 1D, 2D, 3D and 4D."
    else:
        what = f"{variant.label[len('Cellular Noise '):]}: a variant of {FULL.file}."
    return (
        "// Cellular Noise: fast and adaptive procedural cellular noise (Jonchier, Derouet-Jourdan\n"
        f"// and Salvati, JCGT 2019), {what}\n"
        "//\n"
        "// GENERATED FILE, DO NOT EDIT. Written by `python -m generator` from\n"
        f"// {', '.join(source_files)}.\n"
        "// Self-contained: paste it into a Text datablock and use it in a Script node.\n"
        f"// Tables: {', '.join(f'{d}D {tables(d).n_regions} regions x {tables(d).n_neighbors} neighbors' for d in dims)}\n"
        "// (stored as the canonical region's order; other regions by symmetry).\n"
        + ("" if variant == FULL else
           "// A variant computes fewer settings (addon/shader_variants.py) and gives the full\n"
           "// shader's outputs for those: a smaller shader is quicker to optimise and JIT.\n"
           + ("// Core: F1-F4 and F2-F1 only, one octave (Detail 0).\n" if variant.core and not variant.uniform else "")
           + ("// Uniform: F1-F4 and F2-F1 only, Euclidean or Chebychev, the uniform grid in the\n"
              "// optimal order, one octave; no exactness rings (shader_variants.rings_unneeded).\n"
              if variant.uniform else ""))
    )


def generate() -> dict[str, str]:
    """File name -> text of every file in osl/: the full shader and its variants."""
    return {variant.file: _variant_text(variant) for variant in shader_variants.VARIANTS}


def _variant_text(variant: ShaderVariant) -> str:
    dims = [d for d in EMIT_ORDER if d in variant.dimensions]
    hash_defs = [_hash_function(hdef) for hdef in dict.fromkeys(hashes.HASHES.values())]
    parts = [
        header(["addon/vocabulary.py", "addon/shader_variants.py", "generator/tables.py",
                "generator/hashes.py", "generator/emit_osl.py"], variant),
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
        "\n".join(_cell_hash(d) for d in dims), "\n",
        "// Blender 5.x's point hash (hash_int2/3/4_to_vector2/3/4 of its node_hash.h).\n",
        "\n".join(_hash_function(hdef) for hdef in hashes.BLENDER5_HASHES.values()), "\n",
        "\n".join(_cell_fractions(d) for d in dims), "\n",
        "\n".join(_blender_point_color(d) for d in dims), "\n",
        SHARED_FUNCTIONS,
        _query_struct(),
    ]
    for d in dims:
        parts.append(f"\n// ---- {d}D tables (generator/tables.py) ----------------------------------------\n\n")
        parts.append(_tables_osl(d, variant.uniform))
        parts.append(_dimension_osl(d, variant.core, variant.uniform))
    parts.append(_shader(variant))
    return "".join(parts)

"""Writes the OSL of the Cellular Noise node from the generator's definitions.

One shader, ``cellular_noise``, self-contained (it includes only stdosl.h): the hashes
are emitted from ``hashes`` (the same statement text the reference executes), the
tables from ``tables``, and the traversal below mirrors ``reference`` step for step.
Per dimension the code is written out from one template (components named x0, x1, ...),
so each dimension gets small, readable, fully scalar functions.

Dimension, feature, metric, grid and traversal are shader parameters: when they are
constants (unconnected, or constant-folded Menu Switches), OSL's runtime optimizer
removes the branches that are not taken, so one file serves every setting.
"""
from __future__ import annotations

from . import hashes
from addon import vocabulary as vocab
from addon.vocabulary import COORD_LIMIT, MAX_DEPTH

from .tables import DIMENSIONS, tables

SHADER_NAME = "cellular_noise"
OSL_FILE = "cellular_noise.osl"

OFFSET_BITS = 3  # each canonical offset coordinate + 2, in 3 bits
NEIGHBOR_ID_SHIFT = 12  # 10 bits of neighbor id (608 < 1024)
PRIMARY_BIT = 22        # set on primary neighbors: the loop tests their threshold


def _nested(fn: str, items: list[str]) -> str:
    """fn(fn(a, b), c) ...: OSL's min/max take two arguments."""
    expr = items[0]
    for item in items[1:]:
        expr = f"{fn}({expr}, {item})"
    return expr


def _c(prefix: str, d: int, sep: str = ", ") -> str:
    return sep.join(f"{prefix}{i}" for i in range(d))


def _table(kind: str, name: str, values, per_line: int = 12) -> str:
    """A table as an accessor function: OSL has no global variables, and a local array
    initialised from constants is folded into a constant by OSL's optimizer."""
    text = [str(int(v)) if kind == "int" else f"{float(v):.1f}" for v in values]
    rows = [", ".join(text[i:i + per_line]) for i in range(0, len(text), per_line)]
    body = ",\n        ".join(rows)
    return (f"{kind} {name}(int i)\n{{\n    {kind} table[{len(text)}] = {{\n        {body}\n    }};\n"
            f"    return table[i];\n}}\n")


def _int_array(name: str, values) -> str:
    return _table("int", name, values)


def _float_array(name: str, values) -> str:
    return _table("float", name, values)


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
    if locals_:
        body.append(f"    int {', '.join(locals_)};")
    body += [f"    {stmt};" for stmt in hdef.statements()]
    return f"void {hdef.name}({params}, {outs})\n{{\n" + "\n".join(body) + "\n}\n"


def _cell_hash(d: int) -> str:
    """cell_hash_Nd(hash, cell, level, seed, salt) -> 4 ints in [0, 2^24)."""
    cells = _c("x", d)
    pcg, mcg = hashes.HASHES[("PCG", d)], hashes.HASHES[("MCG", d)]
    pcg_args = ("x0, x1, x2, x3 ^ extra" if d == 4 else f"{cells}, extra")
    outs = ["h0", "h1", "h2", "h3"]
    pcg_outs = ", ".join(outs[:len(pcg.outputs)])
    mcg_outs = ", ".join(outs[:len(mcg.outputs)])
    params = ", ".join(f"int x{i}" for i in range(d))
    return f"""\
void cell_hash_{d}d(int hash, {params}, int level, int seed, int salt,
                  output int h0, output int h1, output int h2, output int h3)
{{
    int extra = key_extra(seed, level, salt);
    h3 = 0;
    if (hash == HASH_MCG)
        {mcg.name}({cells}, extra, {mcg_outs});
    else
        {pcg.name}({pcg_args}, {pcg_outs});
}}
"""


# --------------------------------------------------------------------------------------
# per-dimension traversal


def _tables_osl(d: int) -> str:
    T = tables(d)
    canonical = T.canonical_order
    order = [_pack_offset(T.neighbors[n]) | (int(n) << NEIGHBOR_ID_SHIFT)
             | (int(T.is_primary(n)) << PRIMARY_BIT) for n in canonical]
    worley = [_pack_offset(T.neighbors[n]) for n in T.worley_order]
    starts = [k for k, n in enumerate(canonical) if T.is_primary(n)]
    base, sign, axis = [], [], []
    for k in starts:
        o = T.neighbors[canonical[k]]
        ax = int(next(i for i in range(d) if o[i]))
        ring = abs(int(o[ax]))
        base.append(ring - 0.5)
        sign.append(1.0 if o[ax] < 0 else -1.0)
        axis.append(ax)
    depth = [w for n in range(T.n_neighbors) for w in _pack_children(T.depth_orders[n])]
    return "".join([
        f"// {d}D: {T.n_neighbors} neighbors, {T.n_primaries} primary, {T.n_regions} regions.\n",
        f"// Optimal order of the canonical region: offsets (3 bits each, +2) | neighbor id << {NEIGHBOR_ID_SHIFT}\n"
        f"// | primary << {PRIMARY_BIT}.\n",
        _int_array(f"order_{d}d", order),
        "// Primary j of the order: its threshold is base + sign * a[axis].\n",
        _float_array(f"primary_base_{d}d", base),
        _float_array(f"primary_sign_{d}d", sign),
        _int_array(f"primary_axis_{d}d", axis),
        "// Worley's fixed order: real offsets, packed as above.\n",
        _int_array(f"worley_{d}d", worley),
        f"// Depth order per neighbor id: child ids nearest first, 4 bits each, {max(1, (1 << d) // 8)} int(s) per neighbor.\n",
        _int_array(f"depth_{d}d", depth),
    ])


def _dimension_osl(d: int) -> str:
    T = tables(d)
    n_children = 1 << d
    words = max(1, n_children // 8)
    X = _c("x", d)
    iparams = ", ".join(f"int x{i}" for i in range(d))
    fparams_q = ", ".join(f"float q{i}" for i in range(d))
    q_args = _c("q", d)

    def lines(fmt: str, sep: str = "\n") -> str:
        return sep.join(fmt.format(i=i) for i in range(d))

    def transform(src: str, dst: str, base: str, indent: str) -> str:
        """dst_i = base_i + sum_k src_k * M[k][i]: canonical to real offsets."""
        return "\n".join(
            f"{indent}int {dst}{i} = {base.format(i=i)} + " +
            " + ".join(f"{src}{k} * M[{4 * k + i}]" for k in range(d)) + ";"
            for i in range(d))

    def unpack(indent: str) -> str:
        return "\n".join(f"{indent}int o{i} = ((packed >> {OFFSET_BITS * i}) & 7) - 2;"
                         for i in range(d))

    sort_pairs = {2: [(0, 1)], 3: [(0, 1), (1, 2), (0, 1)],
                  4: [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)]}[d]
    sort_code = "\n".join(
        f"    if (a[{j}] > a[{i}]) {{ float t = a[{i}]; a[{i}] = a[{j}]; a[{j}] = t; "
        f"int s = axis[{i}]; axis[{i}] = axis[{j}]; axis[{j}] = s; }}"
        for i, j in sort_pairs)

    # the ring's cells by one flat loop over the (2r+1)^d block: small code, quick to JIT
    strides = ["t"] + [f"(t / {'(' if i > 1 else ''}{' * '.join(['side'] * i)}{')' if i > 1 else ''})"
                       for i in range(1, d)]
    ring_decode = "\n".join(f"            int o{i} = {strides[i]} % side - r;" for i in range(d))

    return f"""
// ---- {d}D ---------------------------------------------------------------------------

// Feature point of leaf (cell, level), in level-0 cell units, and its metric value.
float point_value_{d}d(CellularParams P, {fparams_q}, {iparams}, int level,
                      output float p[4])
{{
    int h0, h1, h2, h3;
    cell_hash_{d}d(P.hash, {X}, level, P.seed, SALT_POINT, h0, h1, h2, h3);
    float size = level_size(level);
{lines("    p[{i}] = (float(x{i}) + 0.5 + P.randomness * (float(h{i}) * UNIT - 0.5)) * size;")}
    return metric_value(P, {" , ".join(f"p[{i}] - q{i}" for i in range(d))}{", 0.0" * (4 - d)});
}}

// Whether cell (x, level) splits into 2^d children.
int splits_{d}d(CellularParams P, {iparams}, int level)
{{
    if (level >= P.depth)
        return 0;
    int h0, h1, h2, h3;
    cell_hash_{d}d(P.hash, {X}, level, P.seed, SALT_SPLIT, h0, h1, h2, h3);
    float size = level_size(level) * P.inv_scale;
    vector centre = vector({", ".join(f"(float(x{i}) + 0.5) * size" for i in range(min(d, 3)))}{", 0.0" * (3 - min(d, 3))});
    float density = clamp(P.density_offset + dot(P.density_gradient, centre), 0.0, 1.0);
    return float(h0) * UNIT < P.split_probability * density;
}}

// Metric value of the distance from q to the box of cell (x, level).
float box_value_{d}d(CellularParams P, {fparams_q}, {iparams}, int level)
{{
    float size = level_size(level);
{lines("    float lo{i} = float(x{i}) * size;")}
    return metric_value(P, {", ".join(f"max(max(lo{i} - q{i}, q{i} - lo{i} - size), 0.0)" for i in range(d))}{", 0.0" * (4 - d)});
}}

// Consider the point of leaf (x, level): insert it among the n best unless it is there.
void candidate_{d}d(CellularParams P, {fparams_q}, {iparams}, int level, output Best B)
{{
    float p[4];
    float m = point_value_{d}d(P, {q_args}, {X}, level, p);
    if (m >= B.value[P.n - 1])
        return;
    if (P.depth > 0) {{  // a coarse leaf is reached through several neighbors
        for (int j = 0; j < 4; j++)
            if (j < P.n && B.level[j] == level && {" && ".join(f"B.cell[{4}*j + {i}] == x{i}" for i in range(d))})
                return;
    }}
    int slot = P.n - 1;
    while (slot > 0 && B.value[slot - 1] > m) {{
        B.value[slot] = B.value[slot - 1];
        B.level[slot] = B.level[slot - 1];
        for (int i = 0; i < {d}; i++)
            B.cell[4 * slot + i] = B.cell[4 * slot - 4 + i];
        slot -= 1;
    }}
    B.value[slot] = m;
    B.level[slot] = level;
{lines("    B.cell[4 * slot + {i}] = x{i};")}
}}

// Cell (x, level) whose ancestors all split: its leaf, or its subtree depth first.
// Children are visited in the order packed in depth_{d}d(order_at..) (order_at < 0: 0, 1, ...),
// mapped to real cells by F + sum_k bit_k * M[k]; boxes farther than F_n are skipped.
void visit_cell_{d}d(CellularParams P, {fparams_q}, {iparams}, int level, int order_at,
                    int M[16], int F[4], output Best B)
{{
    if (!splits_{d}d(P, {X}, level)) {{
        candidate_{d}d(P, {q_args}, {X}, level, B);
        return;
    }}
    int next[{MAX_DEPTH + 1}];
    int top = 0;
    next[0] = 0;
{lines("    int c{i} = x{i};")}
    int lev = level;
    while (top >= 0) {{
        int j = next[top];
        if (j == {n_children}) {{  // subtree done: back to the parent
{lines("            c{i} = c{i} >> 1;")}
            lev -= 1;
            top -= 1;
            continue;
        }}
        next[top] = j + 1;
        int child = j;
        if (order_at >= 0)
            child = (depth_{d}d(order_at + (j >> 3)) >> (4 * (j & 7))) & 15;
{lines("        int b{i} = (child >> {i}) & 1;")}
{transform("b", "y", "2 * c{i} + F[{i}]", "        ")}
        if (box_value_{d}d(P, {q_args}, {_c("y", d)}, lev + 1) >= B.value[P.n - 1])
            continue;
        if (splits_{d}d(P, {_c("y", d)}, lev + 1)) {{
            top += 1;
            next[top] = 0;
{lines("            c{i} = y{i};")}
            lev += 1;
        }} else {{
            candidate_{d}d(P, {q_args}, {_c("y", d)}, lev + 1, B);
        }}
    }}
}}

// Neighbor (x) at the query's leaf level: a coarser leaf, a leaf, or a subtree.
void visit_neighbor_{d}d(CellularParams P, {fparams_q}, {iparams}, int level, int order_at,
                        int M[16], int F[4], output Best B)
{{
    for (int k = 0; k < level; k++) {{
{lines("        int y{i} = x{i} >> (level - k);")}
        if (!splits_{d}d(P, {_c("y", d)}, k)) {{
            candidate_{d}d(P, {q_args}, {_c("y", d)}, k, B);
            return;
        }}
    }}
    visit_cell_{d}d(P, {q_args}, {X}, level, order_at, M, F, B);
}}

// The n nearest points to q (level-0 cell units).
void search_{d}d(CellularParams P, {fparams_q}, output Best B)
{{
    // 1. the leaf that holds q
    int level = 0;
{lines("    int c{i} = int(floor(q{i}));")}
    while (level < P.depth && splits_{d}d(P, {_c("c", d)}, level)) {{
        level += 1;
{lines("        c{i} = int(floor(q{i} * float(1 << level)));")}
    }}
    float size = level_size(level);
{lines("    float u{i} = q{i} * float(1 << level) - float(c{i});")}
    candidate_{d}d(P, {q_args}, {_c("c", d)}, level, B);

    // canonical frame: axes sorted by |u - 1/2| descending; M maps canonical to real
    float a[4];
    int axis[4];
    float sgn[4];
{lines("    a[{i}] = abs(u{i} - 0.5); axis[{i}] = {i}; sgn[{i}] = u{i} < 0.5 ? -1.0 : 1.0;")}
{sort_code}
    int M[16];
    int F[4];
    int identity[16];
    for (int k = 0; k < 16; k++) {{ M[k] = 0; identity[k] = (k % 5 == 0) ? 1 : 0; }}
{lines("    M[4 * {i} + axis[{i}]] = int(sgn[axis[{i}]]);")}
{lines("    F[{i}] = sgn[{i}] < 0.0 ? 1 : 0;")}

    // Steps 2 and 3 run as one loop so that the visit at its end is inlined once (small
    // code, quick to optimise and JIT). Phase 0: the radius-2 neighborhood at the leaf
    // level, in the optimal order (stop before a primary once F_n <= its threshold) or in
    // Worley's order (skip a cell once F_n <= the distance to its box). Phase 1, only if
    // F_n exceeds the distance to everything outside it (the 2^d corners and ring 3):
    // level-0 cells ring by ring, until the ring's lower bound reaches F_n.
    if (P.traversal == TRAVERSAL_WORLEY) {{  // Worley's table holds real offsets
        for (int i = 0; i < 16; i++) M[i] = identity[i];
        for (int i = 0; i < 4; i++) F[i] = 0;
    }}
    float outside = min(1.5 - a[{d - 1}], 2.5 - a[0]) * size;
{lines("    int z{i} = int(floor(q{i}));")}
    float m0 = 1.0;
{lines("    m0 = min(m0, min(q{i} - float(z{i}), 1.0 - (q{i} - float(z{i}))));")}
    int phase = 0;
    int pos = 0;   // phase 0: position in the order
    int prim = 0;  // phase 0: the next primary neighbor
    int r = 0;     // phase 1: ring, and position t in its (2r + 1)^d block
    int t = 0;
    int side = 1;
    while (phase < 2) {{
{lines("        int x{i};")}
        int lev = 0;
        int order_at = -1;
        if (phase == 0) {{
            if (pos == {T.n_neighbors}) {{
                phase = B.value[P.n - 1] <= chebyshev_bound(P, outside) ? 2 : 1;
                for (int i = 0; i < 16; i++) M[i] = identity[i];  // level-0 cells: real frame
                for (int i = 0; i < 4; i++) F[i] = 0;
                continue;
            }}
            int packed = P.traversal == TRAVERSAL_WORLEY ? worley_{d}d(pos) : order_{d}d(pos);
{unpack("            ")}
            if (P.traversal == TRAVERSAL_WORLEY) {{
                float gap = 0.0;
{lines("                gap = max(gap, o{i} > 0 ? float(o{i}) - u{i} : (o{i} < 0 ? u{i} - float(o{i}) - 1.0 : 0.0));")}
                pos += 1;
                if (B.value[P.n - 1] <= chebyshev_bound(P, gap * size))
                    continue;
            }} else {{
                if ((packed >> {PRIMARY_BIT}) & 1) {{
                    float threshold = primary_base_{d}d(prim) + primary_sign_{d}d(prim) * a[primary_axis_{d}d(prim)];
                    prim += 1;
                    if (B.value[P.n - 1] <= chebyshev_bound(P, threshold * size)) {{
                        pos = {T.n_neighbors};  // stop: no later neighbor can be nearer
                        continue;
                    }}
                }}
                pos += 1;
                order_at = {words} * ((packed >> {NEIGHBOR_ID_SHIFT}) & 1023);
            }}
{lines("            x{i} = c{i} + " + " + ".join(f"o{k} * M[{4 * k} + {{i}}]" for k in range(d)) + ";")}
            lev = level;
        }} else {{
            if (t == {"*".join(["side"] * d)}) {{
                r += 1;
                if (r > P.ring_limit || B.value[P.n - 1] <= chebyshev_bound(P, float(r - 1) + m0))
                    break;
                side = 2 * r + 1;
                t = 0;
                continue;
            }}
{ring_decode}
            t += 1;
            if ({_nested("max", [f"abs(o{i})" for i in range(d)])} != r)
                continue;
            if (level == 0 && r <= 2 && !({" && ".join(f"abs(o{i}) == 2" for i in range(d))}))
                continue;  // visited in phase 0 (all but the corners)
{lines("            x{i} = z{i} + o{i};")}
            if (box_value_{d}d(P, {q_args}, {X}, 0) >= B.value[P.n - 1])
                continue;
        }}
        if (P.depth == 0)  // uniform grid: every cell is a leaf (lets OSL drop the tree code)
            candidate_{d}d(P, {q_args}, {X}, 0, B);
        else
            visit_neighbor_{d}d(P, {q_args}, {X}, lev, order_at, M, F, B);
    }}
}}

void cellular_{d}d(CellularParams P, {fparams_q}, output float distance, output color col,
                  output point position, output float w, output float random)
{{
    Best B;
    for (int j = 0; j < 4; j++) {{
        B.value[j] = BIG;
        B.level[j] = -1;  // no leaf: never equal to a real one
    }}
    for (int j = 0; j < 16; j++)
        B.cell[j] = 0;
    search_{d}d(P, {q_args}, B);
    int slot = P.feature == FEATURE_F2_F1 ? 0 : P.n - 1;
    distance = P.feature == FEATURE_F2_F1 ? metric_distance(P, B.value[1]) - metric_distance(P, B.value[0])
                              : metric_distance(P, B.value[P.n - 1]);
{lines("    int x{i} = B.cell[4 * slot + {i}];")}
    float p[4];
    point_value_{d}d(P, {q_args}, {X}, B.level[slot], p);
    position = point({", ".join(f"p[{i}]" if i < d else "0.0" for i in range(3))}) * P.inv_scale;
    w = {"p[3] * P.inv_scale" if d == 4 else "0.0"};
    int h0, h1, h2, h3;
    cell_hash_{d}d(P.hash, {X}, B.level[slot], P.seed, SALT_COLOR, h0, h1, h2, h3);
    col = color(float(h0) * UNIT, float(h1) * UNIT, float(h2) * UNIT);
    cell_hash_{d}d(P.hash, {X}, B.level[slot], P.seed, SALT_RANDOM, h0, h1, h2, h3);
    random = float(h0) * UNIT;
}}
"""


# --------------------------------------------------------------------------------------
# shared parts and the shader

SHARED_FUNCTIONS = f"""\
// Settings after sanitising, shared by every function (like Cycles' VoronoiParams).
struct CellularParams {{
    int n;                 // how many nearest points are searched (F_n)
    int feature;           // FEATURE_* code
    int metric;            // METRIC_* code
    float p;               // Minkowski exponent
    int hash;              // HASH_* code
    int traversal;         // TRAVERSAL_* code
    int depth;             // adaptive grid levels below level 0 (0: uniform grid)
    float split_probability;
    vector density_gradient;
    float density_offset;
    float randomness;
    float inv_scale;
    int seed;
    int ring_limit;        // bound of the exactness search, in level-0 rings
}};

// The n best points so far: metric values ascending, and their leaves.
struct Best {{
    float value[4];
    int cell[16];          // 4 ints per slot
    int level[4];
}};

float level_size(int level) {{ return 1.0 / float(1 << level); }}

// Distances are compared as "metric values": squared for Euclidean, sum |x|^p for Minkowski.
float metric_value(CellularParams P, float x0, float x1, float x2, float x3)
{{
    if (P.metric == METRIC_MANHATTAN)
        return abs(x0) + abs(x1) + abs(x2) + abs(x3);
    if (P.metric == METRIC_CHEBYCHEV)
        return max(max(abs(x0), abs(x1)), max(abs(x2), abs(x3)));
    if (P.metric == METRIC_MINKOWSKI)
        return pow(abs(x0), P.p) + pow(abs(x1), P.p) + pow(abs(x2), P.p) + pow(abs(x3), P.p);
    return x0 * x0 + x1 * x1 + x2 * x2 + x3 * x3;
}}

float metric_distance(CellularParams P, float value)
{{
    if (P.metric == METRIC_EUCLIDEAN)
        return sqrt(value);
    if (P.metric == METRIC_MINKOWSKI)
        return pow(value, 1.0 / P.p);
    return value;
}}

// Metric value below which no point at Chebyshev distance >= t can be (any L_p >= L_inf).
float chebyshev_bound(CellularParams P, float t)
{{
    float c = max(t, 0.0);
    if (P.metric == METRIC_EUCLIDEAN)
        return c * c;
    if (P.metric == METRIC_MINKOWSKI)
        return pow(c, P.p);
    return c;
}}
"""


def _literal(osl_type: str, value) -> str:
    if osl_type == "int":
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
    return f'    {osl_type} {name} = {default}\n        [[ string help = "{help_text}" ]],'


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


def _shader() -> str:
    v = {value.parameter: value for value in vocab.VALUE_INPUTS}
    m = vocab.MENU_BY_PARAMETER
    declarations = "\n".join(_parameter_declaration(name) for name in vocab.SHADER_INPUTS)
    outputs = "\n".join(
        f"    output {o.osl_type} {o.parameter} = {_literal(o.osl_type, (0, 0, 0)) if o.osl_type != 'float' else '0.0'}"
        + ("," if k + 1 < len(vocab.OUTPUTS) else ")")
        for k, o in enumerate(vocab.OUTPUTS))
    gradient = v["DensityGradient"]
    return f"""
shader {SHADER_NAME}(
{declarations}
{outputs}
{{
    // Settings outside their range: the rules of addon/vocabulary.py.
    CellularParams S;
    S.feature = {_menu_code(m["Feature"])};
    S.n = S.feature == FEATURE_F2_F1 ? 2 : S.feature + 1;
    S.metric = {_menu_code(m["Metric"])};
    S.p = {_value_code(v["Exponent"])};
    S.hash = {_menu_code(m["Hash"])};
    S.traversal = {_menu_code(m["Traversal"])};
    int grid = {_menu_code(m["Grid"])};
    S.depth = grid == GRID_ADAPTIVE ? {_value_code(v["MaxDepth"])} : 0;
    S.split_probability = {_value_code(v["SplitProbability"])};
    S.density_gradient = DensityGradient;
    for (int i = 0; i < 3; i++)
        if (!isfinite(S.density_gradient[i]))
            S.density_gradient[i] = {_literal("float", gradient.if_not_finite)};
    S.density_offset = {_value_code(v["DensityOffset"])};
    S.randomness = {_value_code(v["Randomness"])};
    float scale = {_value_code(v["Scale"])};
    S.inv_scale = scale != 0.0 ? 1.0 / scale : 0.0;
    S.seed = Seed;
    int dims = {_menu_code(m["Dimensions"])};
    float bound_exponent = S.metric == METRIC_EUCLIDEAN ? 2.0
        : (S.metric == METRIC_MANHATTAN ? 1.0 : (S.metric == METRIC_CHEBYCHEV ? 1e30 : S.p));
    S.ring_limit = int(floor(2.0 * pow(float(dims), 1.0 / bound_exponent))) + 2;

    point coords = Vector;
    if (!isconnected(Vector))
        getattribute("geom:generated", coords);
    float q[4];
    for (int i = 0; i < 4; i++) {{
        q[i] = (i < 3 ? coords[i] : W) * scale;
        q[i] = isfinite(q[i]) ? clamp(q[i], -{COORD_LIMIT:.1f}, {COORD_LIMIT:.1f}) : 0.0;
    }}
    if (dims == DIMENSIONS_2D)
        cellular_2d(S, q[0], q[1], Distance, Color, Position, OutW, Random);
    else if (dims == DIMENSIONS_4D)
        cellular_4d(S, q[0], q[1], q[2], q[3], Distance, Color, Position, OutW, Random);
    else
        cellular_3d(S, q[0], q[1], q[2], Distance, Color, Position, OutW, Random);
}}
"""


def header(source_files) -> str:
    return (
        "// Cellular Noise: fast and adaptive procedural cellular noise (Jonchier, Derouet-Jourdan\n"
        "// and Salvati, JCGT 2019), F1-F4 on a uniform or adaptive grid in 2D, 3D and 4D.\n"
        "//\n"
        "// GENERATED FILE, DO NOT EDIT. Written by `python -m generator` from\n"
        f"// {', '.join(source_files)}.\n"
        "// Self-contained: paste it into a Text datablock and use it in a Script node.\n"
        f"// Tables: {', '.join(f'{d}D {tables(d).n_regions} regions x {tables(d).n_neighbors} neighbors' for d in DIMENSIONS)}\n"
        "// (stored as the canonical region's order; other regions by symmetry).\n"
    )


def generate() -> dict[str, str]:
    """File name -> text of every file in osl/."""
    hash_defs = []
    for hdef in (hashes.PCG3D, hashes.PCG4D, hashes.MCG2D, hashes.MCG3D, hashes.MCG4D):
        hash_defs.append(_hash_function(hdef))
    parts = [
        header(["addon/vocabulary.py", "generator/tables.py", "generator/hashes.py",
                "generator/emit_osl.py"]),
        '\n#include "stdosl.h"\n\n',
        "#define UNIT (1.0 / 16777216.0)  // hash ints are in [0, 2^24): exact floats in [0, 1)\n",
        "".join(f"#define {name} {value}\n" for name, value in (
            ("SALT_POINT", hashes.SALT_POINT), ("SALT_SPLIT", hashes.SALT_SPLIT),
            ("SALT_COLOR", hashes.SALT_COLOR), ("SALT_RANDOM", hashes.SALT_RANDOM))),
        "#define BIG 1e30\n\n",
        _code_constants(),
        "// ---- hashes (generator/hashes.py) ------------------------------------------------\n\n",
        hashes.HELPERS_OSL, "\n",
        "\n".join(hash_defs), "\n",
        "\n".join(_cell_hash(d) for d in DIMENSIONS), "\n",
        SHARED_FUNCTIONS,
    ]
    for d in DIMENSIONS:
        parts.append(f"\n// ---- {d}D tables (generator/tables.py) ----------------------------------------\n\n")
        parts.append(_tables_osl(d))
        parts.append(_dimension_osl(d))
    parts.append(_shader())
    return {OSL_FILE: "".join(parts)}

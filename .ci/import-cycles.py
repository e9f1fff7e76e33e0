#!/usr/bin/env python3
"""Import cycles between the files of each crate.

A file A "uses" a file B of the same crate when A names an item of B through a
path: `use crate::b::X`, `crate::b::f()`, `super::X`, `self::b::X`, or a child
module by its bare name (`b::X` in the parent). `mod b;` declarations are not
uses. A path to an item that the crate root (or a `mod.rs`) re-exports is
followed to the file that defines it, so `use crate::IoError` in io counts as a
use of `error.rs`, not of `lib.rs`. Uses inside a file's own `#[cfg(test)] mod
tests` count too (they are part of the file).

Prints every cycle (A -> B -> ... -> A), one per strongly connected set of
files, and exits 1 if there is any.

    python3 .ci/import-cycles.py            # every crate under crates/
    python3 .ci/import-cycles.py crates/io  # some crates
    python3 .ci/import-cycles.py --ignore crates/dfa ...   # skip crates
    python3 .ci/import-cycles.py --edges    # also print who uses whom
"""

import os
import re
import sys

IDENT = r"[A-Za-z_][A-Za-z0-9_]*"


def strip(src):
    """Source without comments, string and char literals (kept as `""`)."""
    out, i, n = [], 0, len(src)
    while i < n:
        c = src[i]
        if src.startswith("//", i):
            j = src.find("\n", i)
            i = n if j < 0 else j
        elif src.startswith("/*", i):
            depth, i = 1, i + 2
            while i < n and depth:
                if src.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif src.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    i += 1
        elif re.match(r'b?r(#*)"', src[i:i + 10]) and (i == 0 or not (src[i - 1].isalnum() or src[i - 1] == "_")):
            m = re.match(r'b?r(#*)"', src[i:])
            end = '"' + m.group(1)
            j = src.find(end, i + m.end())
            i = n if j < 0 else j + len(end)
            out.append('""')
        elif c == '"':
            i += 1
            while i < n and src[i] != '"':
                i += 2 if src[i] == "\\" else 1
            i += 1
            out.append('""')
        elif c == "'":
            # char literal ('a', '\n', '\u{..}') or a lifetime ('a)
            m = re.match(r"'(\\.[^']*|[^\\'])'", src[i:])
            if m:
                i += m.end()
                out.append("' '")
            else:
                out.append(c)
                i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def module_files(src_dir):
    """{module path tuple: file} for the crate rooted at src_dir/lib.rs (and main.rs)."""
    mods = {}
    for root, _, files in os.walk(src_dir):
        for f in files:
            if not f.endswith(".rs"):
                continue
            p = os.path.join(root, f)
            rel = os.path.relpath(p, src_dir)[:-3].split(os.sep)
            if rel in (["lib"], ["main"]):
                continue
            if rel[0] == "bin":
                continue
            if rel[-1] == "mod":
                rel = rel[:-1]
            mods[tuple(rel)] = p
    return mods


def expand_tree(raw):
    """Use tree -> list of (path segments, bound name)."""
    raw = raw.strip()
    out = []

    def split_top(t):
        parts, depth, cur = [], 0, ""
        for ch in t:
            if ch == "{":
                depth += 1
            elif ch == "}":
                depth -= 1
            if ch == "," and depth == 0:
                parts.append(cur)
                cur = ""
            else:
                cur += ch
        if cur.strip():
            parts.append(cur)
        return parts

    def walk(prefix, t):
        for part in split_top(t):
            part = part.strip()
            if "{" in part:
                head, body = part.split("{", 1)
                body = body[: body.rfind("}")]
                head = [s.strip() for s in head.split("::") if s.strip()]
                walk(prefix + head, body)
            else:
                name = None
                if " as " in part:
                    part, name = [s.strip() for s in part.split(" as ", 1)]
                segs = [s.strip() for s in part.split("::") if s.strip()]
                if not segs:
                    continue
                if segs[-1] == "self":
                    segs = segs[:-1]
                if name is None:
                    name = segs[-1] if segs else None
                out.append((prefix + segs, name))

    walk([], raw)
    return out


class Crate:
    def __init__(self, src_dir):
        self.src = src_dir
        self.mods = module_files(src_dir)
        # the crate root; a main.rs beside a lib.rs is another crate (it uses the library by name)
        self.roots = [os.path.join(src_dir, r) for r in ("lib.rs", "main.rs") if os.path.exists(os.path.join(src_dir, r))][:1]
        self.text = {}
        for f in list(self.mods.values()) + self.roots:
            with open(f, encoding="utf-8") as fh:
                self.text[f] = strip(fh.read())
        # re-exports per module: {module: {name: absolute path}}
        self.aliases = {}

    def inline_mods(self, text):
        """[(start, end, name)] of inline `mod name { ... }` blocks."""
        res = []
        for m in re.finditer(r"\bmod\s+(" + IDENT + r")\s*\{", text):
            depth, i = 1, m.end()
            while i < len(text) and depth:
                if text[i] == "{":
                    depth += 1
                elif text[i] == "}":
                    depth -= 1
                i += 1
            res.append((m.start(), i, m.group(1)))
        return res

    def module_at(self, base, inl, pos):
        mod = list(base)
        for s, e, name in inl:
            if s < pos < e:
                mod.append(name)
        return tuple(mod)

    def children(self, mod):
        return {k[-1] for k in self.mods if len(k) == len(mod) + 1 and k[: len(mod)] == mod}

    def absolute(self, mod, segs, file_mod):
        """Absolute module path of `segs` named in module `mod` (None: external)."""
        segs = list(segs)
        if not segs:
            return None
        if segs[0] == "crate":
            return tuple(segs[1:])
        cur = list(mod)
        if segs[0] in ("self", "super"):
            while segs and segs[0] in ("self", "super"):
                if segs.pop(0) == "super":
                    if not cur:
                        return None
                    cur.pop()
            return tuple(cur + segs)
        # a bare name: a child module of the file's module (2018 paths)
        if segs[0] in self.children(tuple(mod)) or segs[0] in self.children(file_mod):
            base = tuple(mod) if segs[0] in self.children(tuple(mod)) else file_mod
            return tuple(base) + tuple(segs)
        return None

    def resolve(self, path, root_file, depth=0):
        """The file defining the item at absolute path `path`."""
        path = tuple(path)
        best = ()
        for k in range(len(path), 0, -1):
            if path[:k] in self.mods:
                best = path[:k]
                break
        f = self.mods.get(best, root_file) if best else root_file
        rest = path[len(best):]
        if rest and depth < 8:
            target = self.reexports(f, best).get(rest[0])
            if target is not None:
                return self.resolve(target + rest[1:], root_file, depth + 1)
        return f

    def reexports(self, f, mod):
        key = f
        if key not in self.aliases:
            self.aliases[key] = {}
            text = self.text[f]
            inl = self.inline_mods(text)
            for pos, (segs, name) in [(p, s) for p, t in [(m.start(), m.group(1)) for m in re.finditer(r"\b(?:pub(?:\([^)]*\))?\s+)?use\s+([^;]+);", text)] for s in expand_tree(t)]:
                if self.module_at((), inl, pos):
                    continue  # inside an inline module
                a = self.absolute(mod, segs, mod)
                if a is not None and name and name != "*":
                    self.aliases[key][name] = a
        return self.aliases[key]

    def edges(self):
        g = {}
        files = [(f, m) for m, f in self.mods.items()] + [(r, ()) for r in self.roots]
        for f, base in files:
            root = self.roots[0] if self.roots else None
            if f in self.roots:
                root = f
            text = self.text[f]
            inl = self.inline_mods(text)
            targets = set()
            paths = []
            for m in re.finditer(r"\b(?:pub(?:\([^)]*\))?\s+)?use\s+([^;]+);", text):
                for segs, _ in expand_tree(m.group(1)):
                    if segs and segs[-1] == "*":
                        segs = segs[:-1]
                    paths.append((m.start(), segs))
            body = re.sub(r"\buse\s+[^;]+;", lambda m: " " * len(m.group(0)), text)
            for m in re.finditer(r"(?<![A-Za-z0-9_:])(" + IDENT + r"(?:\s*::\s*" + IDENT + r")+)", body):
                segs = [s.strip() for s in m.group(1).split("::")]
                paths.append((m.start(), segs))
            for pos, segs in paths:
                mod = self.module_at(base, inl, pos)
                a = self.absolute(mod, segs, base)
                if a is None:
                    continue
                t = self.resolve(a, root)
                if t and t != f:
                    targets.add(t)
            g[f] = targets
        return g


def cycles(g):
    """Strongly connected sets of more than one file (Tarjan), each as one cycle."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(g.get(v, ())):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(g):
        if v not in index:
            strong(v)
    res = []
    for comp in out:
        # one shortest cycle through the first file of the set (BFS)
        s = comp[0]
        prev, queue, found = {s: None}, [s], None
        while queue and found is None:
            v = queue.pop(0)
            for w in sorted(g[v]):
                if w == s:
                    found = v
                    break
                if w in comp and w not in prev:
                    prev[w] = v
                    queue.append(w)
        cyc, v = [], found
        while v is not None:
            cyc.append(v)
            v = prev[v]
        res.append((comp, cyc[::-1] + [s]))
    return res


def main(argv):
    ignore = []
    dirs = []
    show = "--edges" in argv
    argv = [a for a in argv if a != "--edges"]
    it = iter(argv)
    for a in it:
        if a == "--ignore":
            ignore.append(os.path.normpath(next(it)))
        else:
            dirs.append(os.path.normpath(a))
    here = os.path.dirname(os.path.abspath(__file__))
    top = os.path.dirname(here)
    if not dirs:
        base = os.path.join(top, "crates")
        dirs = sorted(os.path.join(base, d) for d in os.listdir(base) if os.path.isdir(os.path.join(base, d, "src")))
    found = 0
    for d in dirs:
        rel = os.path.relpath(d, top) if os.path.isabs(d) else d
        if any(os.path.normpath(rel) == i or os.path.normpath(d) == i for i in ignore):
            continue
        c = Crate(os.path.join(d, "src"))
        if show:
            src = os.path.join(d, "src")
            for f, ts in sorted(c.edges().items()):
                print(f"{rel}: {os.path.relpath(f, src)} uses " + ", ".join(sorted(os.path.relpath(t, src) for t in ts)))
        for comp, cyc in cycles(c.edges()):
            found += 1
            names = [os.path.relpath(f, os.path.join(d, "src")) for f in cyc]
            extra = "" if len(comp) == len(cyc) - 1 else f" (one cycle of {len(comp)} files that use each other)"
            print(f"{rel}: " + " -> ".join(names) + extra)
    if found:
        print(f"{found} import cycle(s): move what both files need into a lower module", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

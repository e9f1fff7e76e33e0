"""Regenerate the key tables of docs/configuration.md from crates/dfa/src/params.rs.
Run from the repository root: python3 docs/gen_config_doc.py"""
import re
src = open('crates/dfa/src/params.rs').read()
body = src[src.index('pub struct Params'):src.index('impl Default for Params')]
defs = src[src.index('impl Default for Params'):src.index('/// A parameter with an invalid value.')]
doc = []
out = []
head = open('docs/configuration.md').read().split('\n## ')[0]
for l in body.split('\n'):
    l = l.strip()
    if l.startswith('// ---'):
        out += ['', f'## {l[6:].strip()}', '', '| key | type | default | meaning (unit) (com1DFA key) |', '|---|---|---|---|']
    elif l.startswith('///'):
        doc.append(l[3:].strip())
    elif l.startswith('pub ') and ':' in l:
        name = l[4:l.index(':')]
        ty = l[l.index(':') + 1:].strip().rstrip(',')
        m = re.search(r'\n\s*' + name + r': ([^\n]*),\n', defs)
        d = (m.group(1) if m else '').replace('|', '\\|')
        out.append(f'| `{name}` | {ty} | `{d}` | {" ".join(doc).replace("|", "/")} |')
        doc = []
open('docs/configuration.md', 'w').write(head.rstrip('\n') + '\n' + '\n'.join(out) + '\n')

# the powder-snow cloud's keys (crates/psa/src/params.rs)
src = open('crates/psa/src/params.rs').read()
body = src[src.index('pub struct PsaParams'):src.index('impl Default for PsaParams')]
defs = src[src.index('impl Default for PsaParams'):src.index('/// A cloud parameter outside')]
rows, doc = [], []
for l in body.split('\n'):
    l = l.strip()
    if l.startswith('///'):
        doc.append(l[3:].strip())
    elif l.startswith('pub ') and ':' in l:
        name = l[4:l.index(':')]
        ty = l[l.index(':') + 1:].strip().rstrip(',')
        m = re.search(r'\n\s*' + name + r': ([^\n]*),\n', defs)
        d = (m.group(1) if m else '').replace('|', '\\|')
        rows.append(f'| `{name}` | {ty} | `{d}` | {" ".join(doc).replace("|", "/")} |')
        doc = []
psa = """
## powder-snow cloud (docs/model.md §7)

Off unless `psa = true`. The same keys in a com1DFA-style `.ini` go into a `[PSA]` section
(`psa = True`, `psa_cell_size = 10`, ...). A value outside its range is refused before anything
runs, with the key and the range (`lawine run --check` says so too). With `psa = false` none of
these keys enters the configuration hash, so the names and outputs of dense-only runs do not change.

| key | type | default | meaning (unit) |
|---|---|---|---|
""" + "\n".join(rows) + "\n"
open('docs/configuration.md', 'a').write(psa)

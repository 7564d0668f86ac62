# decoders.py GCZ OUT.tsv (run from anywhere; corpus at /work/shared/corpus or $CORPUS) : per corpus file, best-of-3 CPU time (user+sys) of
# decompressing with gzip -d, xz -d, zstd -d, gcz decode -T 1 (each output to /dev/null).
import os, subprocess, sys, statistics
gcz = sys.argv[1]; out = open(sys.argv[2], 'w')
os.makedirs('/tmp/dec', exist_ok=True)
root = os.environ.get('CORPUS', '/work/shared/corpus')
files = []
for l in open(root + '/MANIFEST.tsv').read().splitlines()[1:]:
    f = l.split('\t')[0]
    if os.path.exists(f"{root}/{f}") and os.path.getsize(f"{root}/{f}") > 5_000_000: continue
    if f.endswith(('.gcode', '.gco', '.nc', '.g', '.ngc', '.txt', '.gx')) and os.path.exists(f'{root}/{f}'):
        files.append(f)
def cpu(cmd):
    best = None
    for _ in range(3):
        with open('/dev/null', 'wb') as dn:
            p = subprocess.Popen(cmd, stdout=dn, stderr=subprocess.DEVNULL)
            _, st, ru = os.wait4(p.pid, 0)
            assert st == 0, cmd
        t = ru.ru_utime + ru.ru_stime
        best = t if best is None else min(best, t)
    return best
rows = []
for f in files:
    src = f'{root}/{f}'; n = os.path.getsize(src); b = f'/tmp/dec/{f.replace("/", "_")}'
    if not os.path.exists(b + '.xz'):
        subprocess.run(f'xz -9e -T1 -c "{src}" > "{b}.xz"; zstd -q -19 --long=27 -c "{src}" > "{b}.zst"; gzip -9 -c "{src}" > "{b}.gz"', shell=True, check=True)
    subprocess.run([gcz, 'encode', '-f', src, '-o', b + '.gcz'], check=True, stderr=subprocess.DEVNULL)
    t = {
        'gzip': cpu(['gzip', '-d', '-c', b + '.gz']),
        'xz': cpu(['xz', '-d', '-c', b + '.xz']),
        'zstd': cpu(['zstd', '-d', '-q', '--long=27', '-c', b + '.zst']),
        'gcz': cpu([gcz, 'decode', '-T', '1', '-f', b + '.gcz', '-o', '/dev/null']),
    }
    sz = {k: os.path.getsize(b + e) for k, e in [('gzip', '.gz'), ('xz', '.xz'), ('zstd', '.zst'), ('gcz', '.gcz')]}
    rows.append((f, n, sz, t))
    print(f, n, *(f'{k} {sz[k]} {n/1e6/max(t[k],1e-4):.1f}' for k in t), sep='\t', file=out, flush=True)
for k in ['gzip', 'xz', 'zstd', 'gcz']:
    sp = [n / 1e6 / max(t[k], 1e-4) for _, n, _, t in rows]
    agg = sum(n for _, n, _, _ in rows) / 1e6 / sum(t[k] for *_, t in rows)
    rat = statistics.median(sz[k] / sz['xz'] for _, _, sz, _ in rows)
    print(f'# {k}: per-file median decode {statistics.median(sp):.1f} MB/s, aggregate {agg:.1f} MB/s, median size vs xz {rat:.3f}', file=out, flush=True)

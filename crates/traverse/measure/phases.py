# Coarse TSC phase profile of the updater (splice::update), for measurement
# only: patches the COPY of the tree given as argv[1] (phases.sh makes it),
# never this checkout. x86_64 only (rdtsc). When the splice's code changes,
# a pattern below may no longer match: the AssertionError shows which.
import sys, glob
root=sys.argv[1]
# the splice's modules and the updater: each pattern is looked for in all of
# them (and must be found in exactly one place)
src=root+'/crates/traverse/src'
paths=sorted(glob.glob(src+'/splice/*.rs'))+[src+'/proposed.rs']
files={q: open(q).read() for q in paths}
prof='''
pub static PROF: [std::sync::atomic::AtomicU64; 16] = [const { std::sync::atomic::AtomicU64::new(0) }; 16];
#[inline(always)]
pub fn tsc() -> u64 { unsafe { core::arch::x86_64::_rdtsc() } }
#[inline(always)]
pub fn acc(k: usize, t0: &mut u64) { let t = tsc(); PROF[k].fetch_add(t - *t0, std::sync::atomic::Ordering::Relaxed); *t0 = t; }
pub static MINS: std::sync::Mutex<[f64; 16]> = std::sync::Mutex::new([f64::INFINITY; 16]);
pub fn snap() { let n = PROF[15].swap(0, std::sync::atomic::Ordering::Relaxed).max(1) as f64; let mut m = MINS.lock().unwrap(); for i in 0..15 { let v = PROF[i].swap(0, std::sync::atomic::Ordering::Relaxed) as f64 / n; if v < m[i] { m[i] = v; } } }
pub fn dump_min() { let names=["setup","diff","cut","p.setup","p.runs","p.hphys","p.pairing","p.write","assemble","issue","rest","cut.loop","cut.specials","","",""]; let mut m = MINS.lock().unwrap(); let mut tot=0.0; for i in 0..11 { tot += m[i]; eprint!("{} {:.1}k  ", names[i], m[i]/1e3); } eprintln!("| sum of mins {:.1}k", tot/1e3); eprintln!("   cut.loop {:.1}k cut.specials {:.1}k diff.merge {:.1}k", m[11]/1e3, m[12]/1e3, m[13]/1e3); *m = [f64::INFINITY; 16]; }
pub fn dump() { let names=["setup","diff","cut","p.setup","p.runs","p.hphys","p.pairing","p.write","assemble","issue","rest","cut.loop","cut.specials","","","n"]; let n = PROF[15].swap(0, std::sync::atomic::Ordering::Relaxed).max(1) as f64; let mut tot = 0.0; for (i,nm) in names.iter().enumerate().take(13) { let v = PROF[i].swap(0, std::sync::atomic::Ordering::Relaxed) as f64 / n; tot += v; eprint!("{nm} {:.1}k  ", v/1e3); } eprintln!("| total {:.1}k cycles per update ({n} updates)", tot/1e3); }
'''
def rep(old,new):
    hits=[q for q in files if old in files[q]]
    assert len(hits)==1, (old, hits)
    files[hits[0]]=files[hits[0]].replace(old,new,1)
rep("/// What an update did.", prof+"/// What an update did.")
# the step modules use the timers of splice/mod.rs
for q in files:
    if '/splice/' in q and not q.endswith('/mod.rs') and not q.endswith('/tests.rs'):
        t=files[q]
        k=t.index('\n\n')  # after the //! lines
        files[q]=t[:k]+"\n\n#[allow(unused_imports)]\nuse super::{acc, tsc};"+t[k:]
rep("""    let mut st = SpliceStats::default();
    let n = next.node_count();""","""    let mut st = SpliceStats::default();
    let mut t0 = tsc();
    let n = next.node_count();""")
rep("""    let removed = sp.diff(prev, &mut added);""","""    acc(0, &mut t0);
    let removed = sp.diff(prev, &mut added);
    acc(1, &mut t0);""")
rep("""    st.runs = sp.b.runs.len() + sp.b.closed.len();""","""    acc(2, &mut t0);
    st.runs = sp.b.runs.len() + sp.b.closed.len();""")
rep("""    st.circuits = circuits.len();""","""    t0 = tsc();
    st.circuits = circuits.len();""")
rep("""    let walk = assemble(next, &prev_walk.steps, circuits, start, &mut st);""","""    let walk = assemble(next, &prev_walk.steps, circuits, start, &mut st);
    acc(8, &mut t0);
    PROF[15].fetch_add(1, std::sync::atomic::Ordering::Relaxed);""")
rep("""        let g = self.g;
        let b = &mut self.b;
        // (leg numbers""","""        let g = self.g;
        let mut t0 = tsc();
        let b = &mut self.b;
        // (leg numbers""")
rep("""        for k in 0..b.runs.len() {
            let r = b.runs[k];""","""        acc(3, &mut t0);
        for k in 0..b.runs.len() {
            let r = b.runs[k];""")
rep("""        b.chains.clear();
        b.chain_steps.clear();""","""        acc(4, &mut t0);
        b.chains.clear();
        b.chain_steps.clear();""")
rep("""        // every end taken once (then `link` is a perfect matching), and""","""        acc(5, &mut t0);
        // every end taken once (then `link` is a perfect matching), and""")
rep("""        let steps = self.steps;
        let b = &mut self.b;
        let jn = std::mem::take(&mut b.jn);""","""        acc(6, &mut t0);
        let steps = self.steps;
        let b = &mut self.b;
        let jn = std::mem::take(&mut b.jn);""")
rep("""        b.jn = jn;
        true
    }""","""        b.jn = jn;
        acc(7, &mut t0);
        true
    }""")
rep("""        let (ng, nn) = merge_diff(pk, nk, &mut gone, &mut new);""","""        let mut tm = tsc();
        let (ng, nn) = merge_diff(pk, nk, &mut gone, &mut new);
        acc(13, &mut tm);""")
rep("""        let dense = 16 * self.b.node.len() > self.g.node_count();""","""        let dense = 16 * self.b.node.len() > self.g.node_count();
        let mut t0 = tsc();""")
rep("""            if diff != 0 || cert.get(p).is_some_and(|&c| c != NIL) {""","""            acc(11, &mut t0);
            if diff != 0 || cert.get(p).is_some_and(|&c| c != NIL) {""")
rep("""        None
    }

    fn push_run(""","""        acc(12, &mut t0);
        None
    }

    fn push_run(""")
rep("""        self.state.issue(next, &walk.steps);
        Ok((Planned::without_fallback(next, walk), stats))""","""        let mut t0 = crate::splice::tsc();
        self.state.issue(next, &walk.steps);
        crate::splice::acc(9, &mut t0);
        let r = Ok((Planned::without_fallback(next, walk), stats));
        crate::splice::acc(10, &mut t0);
        r""")
for q in files:
    open(q,'w').write(files[q])
# the rest: one file at a time
def rep1(old,new):
    global s
    assert old in s, old
    s=s.replace(old,new,1)
p=root+'/crates/traverse/src/lib.rs'
s=open(p).read()
rep1("mod splice;","pub mod splice;")
open(p,'w').write(s)
p=root+'/crates/planner/examples/case.rs'
s=open(p).read()
rep1("""                let p = plan_layers(&geoms, alg).expect("plan");""","""                let p = plan_layers(&geoms, alg).expect("plan");
                if i == 1 { gcz_traverse::splice::snap(); } else { gcz_traverse::splice::PROF.iter().for_each(|a| a.store(0, std::sync::atomic::Ordering::Relaxed)); }""")
rep1("""        println!(
            "{name:24} layers""","""        gcz_traverse::splice::dump_min();
        println!(
            "{name:24} layers""")
rep1("""                println!(
                    "{name}: all layers warm""","""                gcz_traverse::splice::dump();
                println!(
                    "{name}: all layers warm""")
open(p,'w').write(s)

//! Prints the worst relative error of tail tables of several densities (for docs/method.md).
use brume_tables::tail::{self, TailLayout, TailTable};
use brume_tables::Phase;

fn main() {
    let phases = [
        Phase::Isotropic,
        Phase::HenyeyGreenstein { g: 0.9 },
        Phase::HenyeyGreenstein { g: 0.99 },
        Phase::Rayleigh,
        Phase::NishitaHazy,
        Phase::NishitaMurky,
    ];
    let densities: Vec<(usize, usize, usize)> = match std::env::args().nth(1) {
        Some(a) => a
            .split(',')
            .map(|d| {
                let v: Vec<usize> = d.split('x').map(|x| x.parse().unwrap()).collect();
                (v[0], v[1], v[2])
            })
            .collect(),
        None => vec![(32, 8, 32), (64, 8, 32), (96, 8, 32)],
    };
    for phase in phases {
        for &(tpd, outer, apd) in &densities {
            let start = std::time::Instant::now();
            let table = TailTable::bake(phase, TailLayout::with_density(tpd, outer, apd));
            let bake = start.elapsed().as_secs_f64();
            let l = table.layout;
            let mut worst = (0.0f64, 0.0, 0.0);
            for row in (0..l.n_a - 1).step_by(5) {
                for col in (0..l.n_t - 1).step_by(5) {
                    let t = ((l.t_at(col).ln() + l.t_at(col + 1).ln()) / 2.0).exp(); // mid-cell (nearly)
                    let ln_ap = l.ln_a_min + (l.ln_a_max - l.ln_a_min) * (row as f64 + 0.5) / (l.n_a - 1) as f64;
                    let a = ln_ap.exp() / (1.0 + t);
                    let want = tail::tail_direct(&phase, a, t);
                    let rel = ((table.lookup(a, t) - want) / want).abs();
                    if rel > worst.0 {
                        worst = (rel, a, t);
                    }
                }
            }
            println!(
                "{:?} {tpd}x{apd}: {}x{} bake {bake:.2}s worst {:.2e} at a={:.2e} T={:.2e}",
                phase, l.n_t, l.n_a, worst.0, worst.1, worst.2
            );
        }
    }
}

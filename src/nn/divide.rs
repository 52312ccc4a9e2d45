//! The training rows divided as Matlab's `dividerand` divides them (70/15/15), for `lm` and
//! `scg` with `--validation`.

use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand::seq::SliceRandom;

/// Matlab's dividerand 70/15/15: a seeded permutation, cut in three.
pub(super) fn divide(rows: usize, seed: u64) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let mut idx: Vec<usize> = (0..rows).collect();
    // Its own stream, so the division does not move with the initial weights.
    idx.shuffle(&mut Xoshiro256PlusPlus::seed_from_u64(
        seed ^ 0x6469_7669_6465_7261,
    ));
    let n_train = (rows as f64 * 0.70).round() as usize;
    let n_val = (rows as f64 * 0.15).round() as usize;
    let test = idx.split_off(n_train + n_val);
    let val = idx.split_off(n_train);
    (idx, val, test)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn division_is_70_15_15_and_a_permutation() {
        let (a, b, c) = divide(1680, 3);
        assert_eq!((a.len(), b.len(), c.len()), (1176, 252, 252));
        let mut all: Vec<usize> = a.iter().chain(&b).chain(&c).copied().collect();
        all.sort();
        assert_eq!(all, (0..1680).collect::<Vec<_>>());
        assert_eq!(divide(1680, 3), (a, b, c));
    }
}

use super::*;

fn opts(steps: usize, seed: u64) -> TrainOptions {
    TrainOptions { steps, batch_size: 32, learning_rate: 3e-3, seed, deadline: None }
}

/// Rows of `views` 16 x 16 one-channel images, each with a bright 3 x 3 square at a random place;
/// the targets are every view's square centre (column, row), in pixels.
fn squares(rows: usize, views: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let mut rng = Rng::new(seed);
    let side = 16;
    let (mut x, mut y) = (vec![0f32; rows * views * side * side], Vec::new());
    for r in 0..rows {
        for v in 0..views {
            let (cu, cv) = (1 + rng.below(side - 2), 1 + rng.below(side - 2));
            for dv in 0..3 {
                for du in 0..3 {
                    x[((r * views + v) * side + cv + dv - 1) * side + cu + du - 1] = 1.0;
                }
            }
            y.extend([cu as f32, cv as f32]);
        }
    }
    (x, y)
}

fn vector(views: usize, shared: bool) -> ConvConfig {
    ConvConfig {
        views,
        channels: 1,
        height: 16,
        width: 16,
        filters: vec![8, 16],
        shared_encoder: shared,
        head: ConvHead::Vector { latent: 16, hidden: vec![32], outputs: 2 * views },
    }
}

fn mse(p: &[f32], t: &[f32]) -> f64 {
    p.iter().zip(t).map(|(a, b)| f64::from((a - b).powi(2))).sum::<f64>() / t.len() as f64
}

#[test]
fn a_vector_head_reads_where_things_are_in_each_view() {
    for shared in [true, false] {
        let (x, y) = squares(512, 2, 1);
        let (xt, yt) = squares(128, 2, 2);
        let mut m = ConvModel::new(vector(2, shared), 7).unwrap();
        m.fit(&x, &y, 512, &opts(500, 3)).unwrap();
        let err = mse(&m.predict(&xt, 128).unwrap(), &yt);
        // Predicting the mean centre would be off by the spread of 1..14 (variance ~14 px^2).
        assert!(err < 1.5, "shared encoder {shared}: held-out mse {err} px^2");
    }
}

#[test]
fn a_dense_head_segments_pixels() {
    // Class 1 inside the squares, class 0 elsewhere: one-hot targets, 2 x 16 x 16 a row.
    let one_hot = |x: &[f32]| -> Vec<f32> {
        x.chunks(256)
            .flat_map(|img| img.iter().map(|p| 1.0 - p).chain(img.iter().copied()).collect::<Vec<_>>())
            .collect()
    };
    let cfg = ConvConfig {
        views: 1,
        channels: 1,
        height: 16,
        width: 16,
        filters: vec![8, 16],
        shared_encoder: true,
        head: ConvHead::Dense { classes: 2 },
    };
    let (x, _) = squares(256, 1, 4);
    let (xt, _) = squares(64, 1, 5);
    let mut m = ConvModel::new(cfg, 1).unwrap();
    m.fit(&x, &one_hot(&x), 256, &opts(300, 6)).unwrap();
    let p = m.predict(&xt, 64).unwrap();
    let mut right = 0;
    for (img, probs) in xt.chunks(256).zip(p.chunks(512)) {
        for i in 0..256 {
            assert!((probs[i] + probs[256 + i] - 1.0).abs() < 1e-4, "probabilities sum to one");
            right += usize::from((probs[256 + i] > 0.5) == (img[i] > 0.5));
        }
    }
    let accuracy = right as f64 / (64.0 * 256.0);
    // Squares cover 9 of 256 pixels: always answering "background" scores 0.965.
    assert!(accuracy > 0.99, "pixel accuracy {accuracy}");
}

#[test]
fn seeds_repeat_and_a_row_predicts_alone_as_in_a_batch() {
    let (x, y) = squares(64, 2, 8);
    let mut a = ConvModel::new(vector(2, true), 9).unwrap();
    let mut b = ConvModel::new(vector(2, true), 9).unwrap();
    assert_eq!(a.fit(&x, &y, 64, &opts(10, 5)).unwrap(), b.fit(&x, &y, 64, &opts(10, 5)).unwrap());
    let pa = a.predict(&x, 64).unwrap();
    assert_eq!(pa, b.predict(&x, 64).unwrap());
    let alone = a.predict(&x[..512], 1).unwrap();
    assert!(alone.iter().zip(&pa).all(|(p, q)| (p - q).abs() < 1e-4), "{alone:?} vs {:?}", &pa[..4]);
}

#[test]
fn sizes_are_counted_and_bad_shapes_refused() {
    let c = vector(2, true);
    // Encoder 1->8 and 8->16 (3x3 + bias), a 16 x 4 x 4 map projected to 16, MLP 32->32->4.
    assert_eq!(c.parameters(), (9 * 8 + 8) + (9 * 8 * 16 + 16) + (256 * 16 + 16) + (32 * 32 + 32) + (32 * 4 + 4));
    let separate = vector(2, false);
    assert_eq!(separate.parameters() - c.parameters(), (9 * 8 + 8) + (9 * 8 * 16 + 16) + (256 * 16 + 16));
    assert_eq!((c.row_len(), c.outputs()), (512, 4));
    let m = ConvModel::new(c.clone(), 0).unwrap();
    let e = m.predict(&[0.0; 5], 1).unwrap_err();
    assert!(e.to_string().contains("need 512 numbers, got 5"), "{e}");
    let odd = ConvConfig { height: 18, views: 1, head: ConvHead::Dense { classes: 3 }, ..c.clone() };
    let e = ConvModel::new(odd, 0).unwrap_err();
    assert!(e.to_string().contains("multiples of 4"), "{e}");
    let two = ConvConfig { head: ConvHead::Dense { classes: 3 }, ..c.clone() };
    assert!(ConvModel::new(two, 0).unwrap_err().to_string().contains("one view"));
    let none = ConvConfig { filters: vec![], ..c };
    assert!(ConvModel::new(none, 0).unwrap_err().to_string().contains("filters (layers) must be 1..=8"));
}

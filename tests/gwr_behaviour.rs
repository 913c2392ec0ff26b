//! Behaviour the paper reports, on a fixed seeded dataset.

use deixis::gwr::params::GwrParams;
use deixis::gwr::synthetic::gaussian_clusters;
use deixis::gwr::train::{train, Control};

#[test]
fn higher_insertion_threshold_grows_more_nodes_and_error_falls() {
    let data = gaussian_clusters(2000, 40, 5, 0.03, 11);
    let mut nodes = Vec::new();
    for a_t in [0.85, 0.90, 0.95] {
        let p = GwrParams { insertion_threshold: a_t, epochs: 15, seed: 3, ..Default::default() };
        let t = train(&data, &p, &mut |_, _| Control::Continue, None).unwrap();
        let (first, last) = (t.history[0].mean_distance, t.history.last().unwrap().mean_distance);
        eprintln!("a_T {a_t}: {} nodes, {} edges, mean distance {first:.4} → {last:.4}", t.network.len(), t.network.edge_count());
        assert!(last < first, "a_T {a_t}: mean BMU distance should fall: {first} → {last}");
        nodes.push(t.network.len());
    }
    assert!(nodes[0] < nodes[1] && nodes[1] < nodes[2], "nodes {nodes:?}");
}

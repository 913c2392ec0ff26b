//! Training in the viewer on a tiny dataset: live plots while it runs, the
//! topology over the frame afterwards, and model export.
#![cfg(feature = "app")]

mod common;

use std::time::{Duration, Instant};

use common::app::{snap, view_menu};
use deixis::overlay::layers::LayerSettings;
use deixis_viewer::command::{JobCommand, PathPurpose, ViewCommand};
use deixis_viewer::state::settings::Settings;
use deixis_viewer::DeixisApp;
use egui_kittest::kittest::Queryable;

#[test]
fn a_training_run_shows_its_plots_and_then_its_topology() {
    let dir = common::app::tiny_dataset("deixis-ui-tiny-dataset");
    let settings = Settings { layers: LayerSettings::only(deixis::overlay::layers::Layer::GwrTopology), ..Settings::default() };
    let app = DeixisApp::on_path(settings, &dir, 120).unwrap();
    let mut h = common::app::harness_sized(app, [1360.0, 900.0]);
    view_menu(&mut h, "Train a GWR…");
    assert!(h.state().training.open);
    h.get_all_by_label("epochs").next().unwrap().set_value_accesskit(12.0);
    h.run_steps(1);
    assert_eq!(h.state().training.params.epochs, 12);
    h.get_by_label("extract features and train").click();
    h.run_steps(1);
    assert!(h.state().training.running());
    let t = Instant::now();
    while h.state().training.running() && t.elapsed() < Duration::from_secs(300) {
        h.run_steps(1);
        std::thread::sleep(Duration::from_millis(10));
    }
    let tr = &h.state().training;
    assert!(tr.model.is_some(), "{}", tr.status);
    assert_eq!(tr.history.len(), 12, "one plot point per epoch");
    assert!(tr.samples > 50, "{} samples", tr.samples);
    h.run_steps(2);
    snap(&mut h, "training_done");
    h.get_by_label("use in the viewer").click();
    h.run_steps(2);
    assert!(h.state_mut().settle(Duration::from_secs(60)));
    h.run_steps(3);
    let app = h.state();
    assert!(app.gwr.is_some());
    assert!(app.doc.as_ref().unwrap().shown.as_ref().unwrap().analysis.gwr.is_some(), "the frame now has a GWR verdict");
    // Close the window and look at the topology over the frame.
    h.state_mut().apply(ViewCommand::ToggleTraining);
    h.run_steps(2);
    common::app::snap_frame_view(&mut h, "topology_over_frame");
    // Export both layouts.
    let out = common::temp_dir("ui-gwr-export");
    h.state_mut().apply(JobCommand::UsePath(PathPurpose::ExportGwrJson, out.join("model.json")));
    h.state_mut().apply(JobCommand::UsePath(PathPurpose::ExportGwrNpy, out.join("npy")));
    let back = deixis::gwr::model_file::GwrModel::load(&out.join("model.json")).unwrap();
    assert_eq!(back.network.len(), h.state().training.model.as_ref().unwrap().network.len());
    for f in ["weights.npy", "labels.npy", "edges.npy"] {
        assert!(out.join("npy").join(f).exists(), "{f}");
    }
}

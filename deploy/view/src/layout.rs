//! The viewer's layout (a Rerun blueprint): the swarm in 3-D beside each UAV's camera, J over the steps under
//! the 3-D view, every Δ_i and own score under the cameras, and the membership events.

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Grid, Horizontal, SelectionPanel, Spatial2DView, Spatial3DView, Tabs,
    TextLogView, TimePanel, TimeSeriesView, Vertical,
};

/// The layout for a run of UAVs `0..uavs` (more that join later still show in every view but the cameras).
pub fn blueprint(uavs: u32) -> Blueprint {
    let cameras: Vec<ContainerLike> = (0..uavs)
        .map(|n| {
            let origin = format!("/world/uav/{n}/camera");
            let rgb = Spatial2DView::new(format!("UAV {n}"))
                .with_origin(origin.clone())
                .with_contents(["$origin/rgb", "$origin/detections"]);
            let depth =
                Spatial2DView::new(format!("UAV {n} depth")).with_origin(origin).with_contents(["$origin/depth"]);
            Tabs::new([rgb.into(), depth.into()]).into()
        })
        .collect();
    let swarm = Vertical::new([
        // The depth images stay in their tabs: in 3-D they would unproject into a cloud over the city.
        Spatial3DView::new("The swarm")
            .with_origin("/world")
            .with_contents(
                std::iter::once("+ /world/**".to_string())
                    .chain((0..uavs).map(|n| format!("- /world/uav/{n}/camera/depth"))),
            )
            .into(),
        TimeSeriesView::new("J(k) and unique objects")
            .with_origin("/metrics")
            .with_contents(["/metrics/J", "/metrics/unique_objects"])
            .into(),
    ])
    .with_row_shares([0.7, 0.3]);
    let members = Vertical::new([
        Grid::new(cameras).with_grid_columns(2).into(),
        TimeSeriesView::new("Δ_i(k)").with_origin("/metrics/delta").into(),
        Horizontal::new([
            TimeSeriesView::new("s_i(k), own score").with_origin("/metrics/own_score").into(),
            TextLogView::new("Membership").with_origin("/events").into(),
        ])
        .into(),
    ])
    .with_row_shares([0.5, 0.25, 0.25]);
    // The swarm's views fill the window; the viewer's own panels start folded away.
    Blueprint::new(Horizontal::new([swarm.into(), members.into()]).with_column_shares([0.55, 0.45]))
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(TimePanel::new().with_state(PanelState::Collapsed).with_timeline(crate::scene::TIMELINE))
}

//! Every topic, service and action the node serves, made from its parameters and remaps, and
//! a plan published on them; apart, what it serves in every lifecycle state.

use crate::node::lifecycle_services::LifecycleServices;
use crate::node::parameter_services;
use crate::node::params::{NodeParams, WireMapping};
use crate::session::{view_name, PairOutput};
use crate::wire::msgs::grasping_msgs::action::{
    GraspPlanningFeedback, GraspPlanningGoal, GraspPlanningResult,
};
use crate::wire::msgs::moveit_msgs::srv::{GraspPlanningRequest, GraspPlanningResponse};
use crate::wire::msgs::preshape_msgs::msg::{GraspList, GraspPlan};
use crate::wire::msgs::rosgraph_msgs::msg::Clock;
use crate::wire::msgs::sensor_msgs::msg::{CameraInfo, Image, JointState, PointCloud2};
use crate::wire::msgs::tf2_msgs::msg::TFMessage;
use crate::wire::msgs::type_description_interfaces::srv::{
    GetTypeDescriptionRequest, GetTypeDescriptionResponse,
};
use crate::wire::msgs::visualization_msgs::msg::MarkerArray;
use crate::wire::type_description::describe;
use crate::wire::{convert, dds, qos};
use crate::RosError;
use ros2_client::action::ActionServer;
use ros2_client::parameters::raw::ParameterEvent;
use ros2_client::service::{Server, ServiceMapping};
use ros2_client::{ActionTypeName, Name, Publisher, ServiceTypeName, Subscription};

/// A depth view's image and camera info subscriptions.
type DepthView = (Subscription<Image>, Subscription<CameraInfo>);
type PlanningServer = Server<GraspPlanningRequest, GraspPlanningResponse>;
type PlanningAction = ActionServer<GraspPlanningGoal, GraspPlanningResult, GraspPlanningFeedback>;

/// Every topic, service and action the node serves.
pub(super) struct Endpoints {
    /// Every view's topic, the cloud topics first.
    pub(super) cloud_topics: Vec<String>,
    pub(super) clouds: Vec<Subscription<PointCloud2>>,
    /// The depth views' images and camera infos, after the cloud views.
    pub(super) depths: Vec<DepthView>,
    pub(super) tf_static: Subscription<TFMessage>,
    pub(super) tf: Subscription<TFMessage>,
    /// `/clock`, when `use_sim_time`.
    pub(super) clock: Option<Subscription<Clock>>,
    pub(super) plan: Publisher<GraspPlan>,
    pub(super) grasps: Publisher<GraspList>,
    pub(super) markers: Publisher<MarkerArray>,
    pub(super) labels: Vec<Publisher<PointCloud2>>,
    /// `~/best_grasp/joint_states`, when `publish_best_grasp_joints`.
    pub(super) best_joints: Option<Publisher<JointState>>,
    /// `/tf` and the frame name, when `publish_best_grasp_tf`.
    pub(super) best_tf: Option<(Publisher<TFMessage>, String)>,
    /// `~/plan_grasps`.
    pub(super) service: PlanningServer,
    /// `~/grasp_planning`.
    pub(super) action: PlanningAction,
}

/// What the node serves in every state: its parameters, and when managed its lifecycle.
pub(super) struct NodeServices {
    /// `~/get_parameters`, `~/set_parameters`, …
    pub(super) parameters: parameter_services::Services,
    /// `/parameter_events`: each set the node applied.
    pub(super) parameter_events: Publisher<ParameterEvent>,
    /// `~/get_state`, `~/change_state`, … and `~/transition_event`, when `managed`.
    pub(super) lifecycle: Option<LifecycleServices>,
    /// `~/get_type_description`.
    type_descriptions: Server<GetTypeDescriptionRequest, GetTypeDescriptionResponse>,
}

impl NodeServices {
    pub(super) fn new(node: &mut dds::DdsNode, managed: bool) -> Result<Self, RosError> {
        // rclcpp's parameter services QoS (rmw_qos_profile_parameters: reliable, keep last 1000).
        let parameters =
            parameter_services::Services::new(node, ServiceMapping::Enhanced, qos::reliable(1000))?;
        let lifecycle = match managed {
            true => Some(LifecycleServices::new(node, ServiceMapping::Enhanced)?),
            false => None,
        };
        Ok(NodeServices {
            parameters,
            parameter_events: Self::parameter_events(node)?,
            lifecycle,
            type_descriptions: Self::type_descriptions(node)?,
        })
    }

    /// `~/get_type_description`, as every Jazzy node serves it (rcl's services profile).
    fn type_descriptions(
        node: &mut dds::DdsNode,
    ) -> Result<Server<GetTypeDescriptionRequest, GetTypeDescriptionResponse>, RosError> {
        let fqn = node.fully_qualified_name();
        let service = "get_type_description";
        let name = Name::new(&fqn, service).map_err(|e| RosError::dds(service, e))?;
        let srv = "type_description_interfaces/srv/GetTypeDescription";
        dds::prepare_server(&format!("{fqn}/{service}"), srv, qos::SMALL_MESSAGE_BYTES);
        let ty = ServiceTypeName::new("type_description_interfaces", "GetTypeDescription");
        node.create_server(
            ServiceMapping::Enhanced,
            &name,
            &ty,
            qos::services(),
            qos::services(),
        )
        .map_err(|e| RosError::dds("service ~/get_type_description", e))
    }

    /// Answers the type description requests that have come in (a few per poll).
    pub(super) fn serve_type_descriptions(&self) -> bool {
        let mut any = false;
        for _ in 0..parameter_services::PER_POLL {
            let Ok(Some((id, req))) = self.type_descriptions.receive_request() else {
                break;
            };
            any = true;
            // A client that went away is no reason to stop serving the others.
            let _ = self.type_descriptions.send_response(id, describe(&req));
        }
        any
    }

    /// `/parameter_events` as rclcpp publishes it (reliable, keep last 1000).
    fn parameter_events(node: &mut dds::DdsNode) -> Result<Publisher<ParameterEvent>, RosError> {
        let (name, ty) = ("/parameter_events", "rcl_interfaces/msg/ParameterEvent");
        let q = qos::never_waiting(qos::reliable(1000));
        let t = dds::topic(node, name, ty, &q, dds::End::Writer)?;
        node.create_publisher::<ParameterEvent>(&t, None)
            .map_err(|e| RosError::topic(name, e))
    }
}

/// What the planning service's and action's topics need before ros2-client makes them: byte
/// limits on their requests (larger ones than any the node would plan on are dropped unread)
/// and their type hashes. The action's services and topics are under its resolved name.
fn prepare_planning_topics(params: &NodeParams, service: &str, action: &str) {
    let bytes = qos::planning_request_bytes(params.max_points);
    dds::prepare_server(service, "moveit_msgs/srv/GraspPlanning", bytes);
    let services = [
        (
            "send_goal",
            bytes,
            "grasping_msgs/action/GraspPlanning_SendGoal",
        ),
        (
            "get_result",
            qos::SMALL_MESSAGE_BYTES,
            "grasping_msgs/action/GraspPlanning_GetResult",
        ),
        (
            "cancel_goal",
            qos::SMALL_MESSAGE_BYTES,
            "action_msgs/srv/CancelGoal",
        ),
    ];
    for (s, bytes, ty) in services {
        dds::prepare_server(&format!("{action}/_action/{s}"), ty, bytes);
    }
    let feedback = "grasping_msgs/action/GraspPlanning_FeedbackMessage";
    dds::announce_type_hash(&format!("rt{action}/_action/feedback"), feedback);
    let status = "action_msgs/msg/GoalStatusArray";
    dds::announce_type_hash(&format!("rt{action}/_action/status"), status);
}

/// The RPC-over-DDS mapping the service and the action speak (`service_mapping`).
fn service_mapping(params: &NodeParams) -> ServiceMapping {
    match params.service_mapping {
        WireMapping::Enhanced => ServiceMapping::Enhanced,
        WireMapping::Cyclone => ServiceMapping::Cyclone,
    }
}

impl Endpoints {
    pub(super) fn new(
        node: &mut dds::DdsNode,
        params: &NodeParams,
        resolve: &dyn Fn(&str) -> String,
    ) -> Result<Self, RosError> {
        let (cloud_topics, clouds, depths, labels) = Self::views(node, params, resolve)?;
        let (service, action) = Self::planning(node, params, resolve)?;
        let best_joints = match params.publish_best_grasp_joints {
            true => Some(dds::publisher(
                node,
                &resolve("~/best_grasp/joint_states"),
                qos::plans(),
            )?),
            false => None,
        };
        let best_tf = match params.publish_best_grasp_tf {
            true => Some((
                dds::publisher(node, "/tf", qos::transforms())?,
                params.best_grasp_frame.clone(),
            )),
            false => None,
        };
        for t in ["/tf", "/tf_static"] {
            qos::limit_topic(t, qos::TRANSFORMS_BYTES);
        }
        qos::limit_topic("/clock", qos::SMALL_MESSAGE_BYTES);
        let clock = match params.use_sim_time {
            true => Some(dds::subscribe(node, "/clock", qos::clock())?),
            false => None,
        };
        Ok(Endpoints {
            tf_static: dds::subscribe(node, "/tf_static", qos::latched())?,
            tf: dds::subscribe(node, "/tf", qos::transforms())?,
            clock,
            plan: dds::publisher(node, &resolve("~/grasp_plan"), qos::plans())?,
            grasps: dds::publisher(node, &resolve("~/grasps"), qos::plans())?,
            markers: dds::publisher(node, &resolve("~/markers"), qos::plans())?,
            best_joints,
            best_tf,
            cloud_topics,
            clouds,
            depths,
            labels,
            service,
            action,
        })
    }

    /// Every view's topic, the cloud views' subscriptions, the depth views' (image and camera
    /// info), and each view's labelled-cloud publisher.
    #[allow(clippy::type_complexity)]
    fn views(
        node: &mut dds::DdsNode,
        params: &NodeParams,
        resolve: &dyn Fn(&str) -> String,
    ) -> Result<
        (
            Vec<String>,
            Vec<Subscription<PointCloud2>>,
            Vec<DepthView>,
            Vec<Publisher<PointCloud2>>,
        ),
        RosError,
    > {
        let views = params.view_topics();
        let cloud_topics: Vec<String> = views.iter().map(|t| resolve(t)).collect();
        // A view larger than max_points allows is dropped unread (wire::qos::limit_topic).
        for t in &cloud_topics {
            qos::limit_topic(t, qos::planning_request_bytes(params.max_points));
        }
        let mut clouds = Vec::new();
        for t in &cloud_topics[..params.cloud_topics.len()] {
            clouds.push(dds::subscribe(node, t, qos::sensor_data())?);
        }
        let mut depths = Vec::new();
        for t in &cloud_topics[params.cloud_topics.len()..] {
            let info = camera_info_topic(t);
            qos::limit_topic(&info, qos::SMALL_MESSAGE_BYTES);
            depths.push((
                dds::subscribe(node, t, qos::sensor_data())?,
                dds::subscribe(node, &info, qos::sensor_data())?,
            ));
        }
        let mut labels = Vec::new();
        for t in &views {
            let topic = resolve(&format!("~/labels/{}", view_name(t)));
            labels.push(dds::publisher(node, &topic, qos::clouds())?);
        }
        Ok((cloud_topics, clouds, depths, labels))
    }

    /// `~/plan_grasps` and `~/grasp_planning`.
    fn planning(
        node: &mut dds::DdsNode,
        params: &NodeParams,
        resolve: &dyn Fn(&str) -> String,
    ) -> Result<(PlanningServer, PlanningAction), RosError> {
        let name = |t: &str| {
            let full = resolve(t);
            Name::parse(&full).map_err(|e| RosError::topic(&full, e))
        };
        prepare_planning_topics(
            params,
            &resolve("~/plan_grasps"),
            &resolve("~/grasp_planning"),
        );
        let service = node
            .create_server(
                service_mapping(params),
                &name("~/plan_grasps")?,
                &ServiceTypeName::new("moveit_msgs", "GraspPlanning"),
                qos::services(),
                qos::services(),
            )
            .map_err(|e| RosError::dds("service ~/plan_grasps", e))?;
        let action = node
            .create_action_server(
                service_mapping(params),
                &name("~/grasp_planning")?,
                &ActionTypeName::new("grasping_msgs", "GraspPlanning"),
                ros2_client::action::ActionServerQosPolicies {
                    goal_service: qos::services(),
                    result_service: qos::services(),
                    cancel_service: qos::services(),
                    feedback_publisher: qos::services(),
                    status_publisher: qos::action_status(),
                },
            )
            .map_err(|e| RosError::dds("action ~/grasp_planning", e))?;
        Ok((service, action))
    }

    /// Publishes a plan: GraspPlan, its grasps as moveit_msgs/Grasp, markers; for a pair of the
    /// stream also the labelled views and the best grasp's hand. Returns the outputs a write
    /// failed on: a subscriber that left the writer's window unacknowledged (stalled, or gone
    /// without a word) costs it that sample, never the others their plans.
    pub(super) fn publish(
        &self,
        out: PairOutput,
        grasps: GraspList,
        stream: bool,
    ) -> Vec<&'static str> {
        let mut failed = Vec::new();
        let mut check = |what: &'static str, sent: bool| {
            if !sent {
                failed.push(what);
            }
        };
        // The best grasp's hand for RViz: its preshape and wrist, stamped as its plan.
        if let (true, Some(g)) = (stream, out.plan.grasps.first()) {
            let header = &out.grasp_plan.header;
            if let Some(p) = &self.best_joints {
                check(
                    "~/best_grasp/joint_states",
                    p.publish(convert::preshape_joint_state(g, header)).is_ok(),
                );
            }
            if let Some((p, frame)) = &self.best_tf {
                check(
                    "/tf",
                    p.publish(convert::wrist_transform(g, header, frame))
                        .is_ok(),
                );
            }
        }
        check("~/grasp_plan", self.plan.publish(out.grasp_plan).is_ok());
        check("~/grasps", self.grasps.publish(grasps).is_ok());
        check("~/markers", self.markers.publish(out.markers).is_ok());
        if stream {
            for (p, l) in self.labels.iter().zip(out.labels) {
                check("~/labels/*", p.publish(l).is_ok());
            }
        }
        failed
    }
}

/// A depth image topic's camera info, as image_transport pairs them: the sibling `camera_info`
/// (`/camera/depth/image_rect_raw` → `/camera/depth/camera_info`).
pub(super) fn camera_info_topic(image: &str) -> String {
    match image.rsplit_once('/') {
        Some((ns, _)) => format!("{ns}/camera_info"),
        None => "camera_info".into(),
    }
}

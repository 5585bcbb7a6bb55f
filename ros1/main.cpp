// stylecast-ros1: the stylecast bus into ROS 1. Subscribes like `stylecast topic` (to a node and
// to the simulator or rig that feeds it) and publishes, per subject, the predicted window and
// the observed pose as visualization_msgs/MarkerArray (ros1/markers.hpp), latched, on
//   PREFIX/prediction/<subject>   PREFIX/observed/<subject>        (PREFIX: /stylecast)
// so RViz draws them and `rostopic echo` shows them. With --tf-in it also reads a tracked body
// from ROS tf (ros1/tf_body.hpp) and publishes it on --tf-pub as skeleton/<subject> (latched) and
// pose/<subject>, the stream a node subscribes to. Built only where Debian's ROS 1 packages are
// installed (ros1/CMakeLists.txt).
#include <ros/ros.h>
#include <tf2_msgs/TFMessage.h>

#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "markers.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/stop_signal.hpp"
#include "stylecast/live/subject_streams.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/latched_publisher.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"
#include "stylecast/transport/topic.hpp"
#include "subscription.hpp"
#include "tf_body.hpp"

namespace stylecast::ros1 {
namespace {

namespace tr = transport;

struct BridgeOptions {
  tools::Subscription sub{"stylecast-ros1", {}, {}, {}, {}};
  std::string prefix = "/stylecast";
  MarkerOptions markers;
  std::size_t max_subjects = 256;
  double duration_s = 0;
  bool no_observed = false;
  bool quiet = false;
  // --tf-in: a tracked body from ROS tf onto the stylecast bus.
  std::string tf_subject, tf_root, tf_prefix, tf_pub;
  double tf_rate_hz = 30;
};

/// A body from ROS tf, published on the stylecast bus (--tf-in). Runs in the ROS callback.
class TfInput {
 public:
  TfInput(const BridgeOptions& opt, tr::Context& context)
      : opt_(opt), publisher_(context, "stylecast-ros1"), latched_(publisher_), body_(opt.tf_root, opt.tf_prefix) {
    endpoint_ = publisher_.bind(opt.tf_pub);
  }
  const std::string& endpoint() const { return endpoint_; }
  std::uint64_t frames() const { return frames_; }

  void on_tf(const tf2_msgs::TFMessage& msg) {
    std::vector<TfTransform> transforms;
    transforms.reserve(msg.transforms.size());
    for (const auto& t : msg.transforms) {
      TfTransform x;
      x.parent = t.header.frame_id;
      x.child = t.child_frame_id;
      x.translation = {t.transform.translation.x, t.transform.translation.y, t.transform.translation.z};
      x.rotation = Eigen::Quaterniond(t.transform.rotation.w, t.transform.rotation.x, t.transform.rotation.y,
                                      t.transform.rotation.z);
      x.stamp_s = t.header.stamp.toSec();
      transforms.push_back(std::move(x));
    }
    const bool had_skeleton = body_.skeleton().has_value();
    if (!body_.add(transforms)) {
      latched_.poll();
      return;
    }
    const kinematics::Skeleton& skeleton = *body_.skeleton();
    if (!had_skeleton) {
      msgs::Skeleton m = tr::skeleton_to_msg(skeleton, 1.0 / opt_.tf_rate_hz);
      m.mutable_header()->set_subject_id(opt_.tf_subject);
      publisher_.stamp(tr::skeleton_topic(opt_.tf_subject), *m.mutable_header());
      latched_.publish(tr::skeleton_topic(opt_.tf_subject), m);
      if (!opt_.quiet)
        std::cerr << opt_.sub.command << ": tf body " << opt_.tf_root << ": " << skeleton.joint_count()
                  << " joints, publishing " << tr::skeleton_topic(opt_.tf_subject) << " and "
                  << tr::pose_topic(opt_.tf_subject) << " on " << endpoint_ << std::endl;
    }
    msgs::PoseFrame m = tr::pose_to_msg(tr::PoseLayout::of(skeleton), body_.pose(), frames_++);
    m.mutable_header()->set_subject_id(opt_.tf_subject);
    // The capture time is the tf stamp (ROS time: the system clock unless simulated).
    const double stamp = body_.stamp_s() > 0 ? body_.stamp_s() : ros::Time::now().toSec();
    *m.mutable_header()->mutable_capture_time() = tr::to_timestamp(std::chrono::system_clock::time_point(
        std::chrono::duration_cast<std::chrono::system_clock::duration>(std::chrono::duration<double>(stamp))));
    publisher_.stamp(tr::pose_topic(opt_.tf_subject), *m.mutable_header());
    publisher_.publish(tr::pose_topic(opt_.tf_subject), m);
    latched_.poll();
  }

 private:
  const BridgeOptions& opt_;
  tr::Publisher publisher_;
  tr::LatchedPublisher latched_;
  TfBody body_;
  std::string endpoint_;
  std::uint64_t frames_ = 0;
};

ros::Time ros_time(const google::protobuf::Timestamp& t) {
  ros::Time time;
  time.fromNSec(static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                               tr::to_system_time(t).time_since_epoch())
                                               .count()));
  return time;
}

void run_bridge(const BridgeOptions& opt) {
  const std::string& command = opt.sub.command;
  if (!ros::master::check())
    tools::fail(command, tools::kExitBadEndpoint,
                "no ROS master at " + ros::master::getURI() + " (start roscore, or set ROS_MASTER_URI)");
  ros::NodeHandle node;
  tr::Context context;
  std::unique_ptr<TfInput> tf_input;
  ros::Subscriber tf_subscriber;
  if (!opt.tf_subject.empty()) {
    tf_input = std::make_unique<TfInput>(opt, context);
    tf_subscriber = node.subscribe("/tf", 100, &TfInput::on_tf, tf_input.get());
    if (!opt.quiet)
      std::cerr << command << ": /tf frames under " << opt.tf_root << " -> " << tf_input->endpoint() << " as subject "
                << opt.tf_subject << std::endl;
  }
  if (opt.sub.endpoints.empty()) {  // tf in only
    install_stop_handlers();
    const auto start = std::chrono::steady_clock::now();
    while (ros::ok() && !stop_requested() &&
           (opt.duration_s <= 0 ||
            std::chrono::steady_clock::now() - start < std::chrono::duration<double>(opt.duration_s))) {
      ros::spinOnce();
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    if (!opt.quiet) std::cerr << command << ": stopped: " << tf_input->frames() << " tf poses published" << std::endl;
    ros::shutdown();
    return;
  }
  tools::Connection connection = tools::open_subscriber(opt.sub);
  if (!opt.quiet)
    std::cerr << command << ": " << tools::endpoints_text(opt.sub.endpoints) << " -> ROS master " << ros::master::getURI()
              << ": " << opt.prefix << "/prediction/<subject>" << (opt.no_observed ? "" : ", " + opt.prefix + "/observed/<subject>")
              << " (visualization_msgs/MarkerArray, frame " << opt.markers.frame_id << ")" << std::endl;

  live::SubjectStreams streams(opt.max_subjects);  // a flood of subject ids costs bounded memory and publishers
  std::map<std::string, ros::Publisher> publishers;  // by ROS topic
  std::uint64_t windows = 0, poses = 0;
  auto publisher = [&](const std::string& kind, const std::string& subject) -> ros::Publisher& {
    const std::string topic = opt.prefix + "/" + kind + "/" + ros_name(subject);
    auto it = publishers.find(topic);
    if (it == publishers.end()) {
      // Latched: a subscriber that joins late (rostopic echo) gets the newest at once.
      it = publishers.emplace(topic, node.advertise<visualization_msgs::MarkerArray>(topic, 10, true)).first;
      if (!opt.quiet) std::cerr << command << ": publishing " << topic << std::endl;
    }
    return it->second;
  };

  tools::ReceiveLoop loop(opt.sub, connection.subscriber, opt.duration_s, opt.quiet);
  while (!loop.done() && ros::ok()) {
    std::optional<tools::Received> r = loop.next(tf_input ? std::chrono::steady_clock::now() + std::chrono::milliseconds(2)
                                                          : tools::ReceiveLoop::Clock::time_point::max());
    if (tf_input) ros::spinOnce();
    if (!r || !r->decoded) continue;
    const tr::Envelope& envelope = *r->decoded;
    live::StreamUpdate update = streams.add(envelope);
    if (update.kind == live::StreamUpdate::Kind::kPredicted) {
      const auto& window = std::get<msgs::PredictedWindow>(envelope.message);
      const auto& skeleton = *streams.subjects().at(update.subject).skeleton;
      publisher("prediction", update.subject)
          .publish(skeleton_markers(skeleton, update.prediction.positions_mm, ros_time(window.header().capture_time()),
                                    false, opt.markers));
      ++windows;
    } else if (update.kind == live::StreamUpdate::Kind::kObserved && !opt.no_observed) {
      const auto& pose = std::get<msgs::PoseFrame>(envelope.message);
      const auto& skeleton = *streams.subjects().at(update.subject).skeleton;
      publisher("observed", update.subject)
          .publish(skeleton_markers(skeleton, {update.observed.positions_mm}, ros_time(pose.header().capture_time()), true,
                                    opt.markers));
      ++poses;
    }
  }
  if (!opt.quiet)
    std::cerr << command << ": stopped: " << windows << " windows and " << poses << " poses published on "
              << publishers.size() << " ROS topics" << (streams.ignored() ? ", " + std::to_string(streams.ignored()) + " messages of subjects beyond --max-subjects ignored" : "")
              << std::endl;
  ros::shutdown();
}

}  // namespace
}  // namespace stylecast::ros1

int main(int argc, char** argv) {
  // ROS's own arguments (remappings such as __name:=bridge, __master:=URI) are taken out here.
  ros::init(argc, argv, "stylecast_ros1", ros::init_options::NoSigintHandler);
  using stylecast::ros1::BridgeOptions;
  auto opt = std::make_shared<BridgeOptions>();
  CLI::App app{"stylecast-ros1: stylecast's predictions and poses as ROS 1 MarkerArrays (RViz draws them)",
               "stylecast-ros1"};
  app.add_option("--sub", opt->sub.endpoints, "Publisher endpoint(s): the node, and the sim or rig for the observed poses")
      ->type_name("ENDPOINT");
  const std::string tf = "Poses from ROS tf (a tracked body, one frame per joint)";
  app.add_option("--tf-in", opt->tf_subject, "Read a tracked body from /tf and publish it as this stylecast subject")
      ->type_name("SUBJECT")->group(tf);
  app.add_option("--tf-root", opt->tf_root, "The body's root frame id (its hips or pelvis); its parent is the world")
      ->type_name("FRAME")->group(tf);
  app.add_option("--tf-prefix", opt->tf_prefix, "Taken off the frame ids for the joint names (e.g. body1_)")
      ->type_name("PREFIX")->group(tf);
  app.add_option("--tf-pub", opt->tf_pub, "Endpoint to bind for skeleton/<subject> and pose/<subject> (a node's --sub)")
      ->type_name("ENDPOINT")->group(tf);
  app.add_option("--tf-rate", opt->tf_rate_hz, "The tracker's rate (Hz), said in the Skeleton message")
      ->capture_default_str()->check(stylecast::cli::in_range(1.0, 2000.0))->group(tf);
  app.add_option("--topics", opt->sub.topics, "stylecast topics to take (default: all)")->type_name("PREFIX");
  app.add_option("--prefix", opt->prefix, "Namespace of the ROS topics")->capture_default_str();
  app.add_option("--frame-id", opt->markers.frame_id, "header.frame_id of every marker")->capture_default_str();
  app.add_option("--lifetime", opt->markers.lifetime_s, "Seconds RViz keeps a marker that is not renewed")
      ->capture_default_str()
      ->check(stylecast::cli::positive());
  app.add_option("--max-subjects", opt->max_subjects, "Subjects bridged at most (more are ignored and counted)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--no-observed", opt->no_observed, "Only the predictions, not the observed poses");
  app.add_option("--duration", opt->duration_s, "Seconds to run (default: until Ctrl-C)")->check(stylecast::cli::positive());
  app.add_flag("-q,--quiet", opt->quiet, "No start and end lines on stderr");
  stylecast::tools::add_curve_client_options(&app, opt->sub.curve_key, opt->sub.curve_server_key);
  app.footer(
      "Markers: metres, Z up (a Y-up skeleton is turned +90 degrees about X), stamped with the capture time of the\n"
      "(last observed) frame. prediction/<subject>: per predicted frame k, a SPHERE_LIST of its joints (ns joints, id k)\n"
      "and a LINE_LIST of its bones (ns bones, id k), orange fading with the horizon; observed/<subject>: the same for\n"
      "the newest pose, blue. Subject names become ROS names ([A-Za-z0-9_], starting with a letter: walker-2 ->\n"
      "walker_2). The ROS master comes from ROS_MASTER_URI (or __master:=URI).\n"
      "Exit codes: 0 done (also after Ctrl-C), 1 no ROS master, a bad endpoint or a transport failure, 2 bad command line");
  app.callback([opt] {
    if (opt->sub.endpoints.empty() && opt->tf_subject.empty())
      throw CLI::ValidationError("--sub", "needs an endpoint (or --tf-in for tf input alone)");
    if (!opt->tf_subject.empty() && (opt->tf_root.empty() || opt->tf_pub.empty()))
      throw CLI::ValidationError("--tf-in", "needs --tf-root FRAME and --tf-pub ENDPOINT");
    if (!opt->tf_subject.empty() && !stylecast::transport::is_valid_name(opt->tf_subject))
      throw CLI::ValidationError("--tf-in", "'" + opt->tf_subject + "' is not a valid subject name");
    stylecast::ros1::run_bridge(*opt);
  });
  return stylecast::tools::run_app(app, argc, argv);
}

// stylecast-ros1: the stylecast bus into ROS 1. Subscribes like `stylecast topic` (to a node and
// to the simulator or rig that feeds it) and publishes, per subject, the predicted window and
// the observed pose as visualization_msgs/MarkerArray (ros1/markers.hpp), latched, on
//   PREFIX/prediction/<subject>   PREFIX/observed/<subject>        (PREFIX: /stylecast)
// so RViz draws them and `rostopic echo` shows them. Built only where Debian's ROS 1 packages
// are installed (ros1/CMakeLists.txt).
#include <ros/ros.h>

#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "markers.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/live/subject_streams.hpp"
#include "stylecast/transport/time.hpp"
#include "subscription.hpp"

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
    std::optional<tools::Received> r = loop.next();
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
      ->required()
      ->type_name("ENDPOINT");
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
  app.callback([opt] { stylecast::ros1::run_bridge(*opt); });
  return stylecast::tools::run_app(app, argc, argv);
}

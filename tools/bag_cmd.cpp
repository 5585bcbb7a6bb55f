// stylecast bag record|info|play: record topics into MCAP files (bag/bag.hpp), say what a
// recording holds, and publish it again on its recorded timing, as `ros2 bag` does.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "stylecast/bag/bag.hpp"
#include "stylecast/common/atomic_file.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/common/stop_signal.hpp"
#include "stylecast/transport/socket.hpp"
#include "subscription.hpp"

namespace stylecast::tools {
namespace {

namespace tr = stylecast::transport;
using Json = nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

/// "2026-12-18T20:41:07.123Z"
std::string utc_text(std::uint64_t ns) {
  const std::time_t s = static_cast<std::time_t>(ns / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char text[40];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%S", &tm);
  char ms[8];
  std::snprintf(ms, sizeof ms, ".%03dZ", static_cast<int>(ns / 1'000'000 % 1000));
  return std::string(text) + ms;
}

std::string bytes_text(double bytes) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(1);
  if (bytes >= 1e6)
    out << bytes / 1e6 << " MB";
  else if (bytes >= 1e3)
    out << bytes / 1e3 << " kB";
  else
    out << std::setprecision(0) << bytes << " B";
  return out.str();
}

/// CPU seconds this process has used (user + system).
double cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  auto seconds = [](const timeval& t) { return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_usec) * 1e-6; };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

// ---------------------------------------------------------------------------------------
// record

struct RecordOptions {
  Subscription sub{"stylecast bag record", {}, {}, {}, {}};
  std::string out;
  double duration_s = 0;
  std::string compression = "zstd";
  double chunk_seconds = 1.0;
  bool quiet = false;
};

void run_record(const RecordOptions& opt) {
  bag::McapWriterOptions writer_options;
  writer_options.compression = opt.compression == "none" ? bag::Compression::kNone : bag::Compression::kZstd;
  writer_options.chunk_duration_ns = static_cast<std::uint64_t>(opt.chunk_seconds * 1e9);
  Connection connection = open_subscriber(opt.sub);
  std::unique_ptr<bag::BagWriter> writer;
  try {
    writer = std::make_unique<bag::BagWriter>(opt.out, writer_options);
  } catch (const InputError& e) {
    fail(opt.sub.command, 1, e.what());
  }
  if (!opt.quiet)
    std::cerr << opt.sub.command << ": recording " << filters_text(opt.sub.topics) << " from "
              << endpoints_text(opt.sub.endpoints) << " into " << opt.out << " ("
              << (opt.duration_s > 0 ? std::to_string(opt.duration_s) + " s" : std::string("until Ctrl-C")) << ")"
              << std::endl;
  const std::vector<TopicFilter> filters = parse_filters(opt.sub.command, opt.sub.topics);
  ReceiveLoop loop(opt.sub, connection.subscriber, opt.duration_s, opt.quiet);
  const double cpu_start = cpu_seconds();
  std::map<std::string, std::uint64_t> rejected;  // by decode error
  Clock::time_point last_flush = loop.start(), next_progress = loop.start() + std::chrono::seconds(10);
  const auto flush_every = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt.chunk_seconds));
  while (!loop.done()) {
    std::optional<Received> r = loop.next();
    const Clock::time_point now = Clock::now();
    if (r) {
      // Prefix subscriptions of ZeroMQ also deliver pose/S10 to pose/S1: keep what was asked.
      if (!r->frames.empty() && !matches(filters, r->frames[0])) continue;
      if (auto failure = writer->record(r->frames, unix_ns(r->wall_time)))
        ++rejected[std::string(tr::to_string(failure->error))];
    }
    // A stream that pauses still gets its chunk onto the disk: a kill loses at most this much.
    if (now - last_flush >= flush_every) {
      writer->flush();
      last_flush = now;
    }
    if (!opt.quiet && now >= next_progress) {
      const auto& s = writer->statistics();
      std::cerr << opt.sub.command << ": " << s.messages << " messages, " << bytes_text(static_cast<double>(s.bytes_written))
                << " in " << std::fixed << std::setprecision(0) << loop.elapsed_s() << " s" << std::endl;
      next_progress = now + std::chrono::seconds(10);
    }
  }
  std::map<std::string, std::string> notes{{"endpoints", endpoints_text(opt.sub.endpoints)},
                                           {"topics", filters_text(opt.sub.topics)}};
  std::uint64_t rejected_total = 0;
  for (const auto& [error, n] : rejected) {
    notes["rejected." + error] = std::to_string(n);
    rejected_total += n;
  }
  writer->add_metadata("stylecast.recording", notes);
  writer->close();
  const double elapsed = loop.elapsed_s();
  const double cpu = cpu_seconds() - cpu_start;
  if (!opt.quiet) {
    const auto& s = writer->statistics();
    std::cerr << opt.sub.command << ": wrote " << opt.out << ": " << s.messages << " messages in " << s.chunks
              << " chunks, " << bytes_text(static_cast<double>(s.bytes_written));
    if (s.messages > 0)
      std::cerr << " (" << std::fixed << std::setprecision(1)
                << static_cast<double>(s.bytes_written) / static_cast<double>(s.messages) << " bytes a message, payloads "
                << static_cast<double>(s.payload_bytes) / static_cast<double>(s.messages) << ")";
    std::cerr << "; CPU " << std::fixed << std::setprecision(1) << (elapsed > 0 ? 100.0 * cpu / elapsed : 0.0)
              << " % of one core over " << std::setprecision(1) << elapsed << " s";
    if (rejected_total > 0) std::cerr << "; " << rejected_total << " rejected by the decoder, not recorded";
    std::cerr << std::endl;
  }
}

// ---------------------------------------------------------------------------------------
// info

Json info_json(const bag::BagInfo& info) {
  Json topics = Json::array();
  for (const bag::BagTopicInfo& t : info.topics) {
    Json publishers = Json::array();
    for (const tr::PublisherReport& p : t.report.publishers)
      publishers.push_back({{"publisher_id", p.publisher_id},
                            {"messages", p.messages},
                            {"missing", p.sequence.missing},
                            {"gaps", p.sequence.gaps},
                            {"duplicates", p.sequence.duplicates},
                            {"out_of_order", p.sequence.out_of_order},
                            {"restarts", p.sequence.restarts}});
    topics.push_back({{"topic", t.topic},
                      {"type", t.type},
                      {"messages", t.messages},
                      {"payload_bytes", t.payload_bytes},
                      {"first_ns", t.first_ns},
                      {"last_ns", t.last_ns},
                      {"rate_hz", t.rate_hz ? Json(*t.rate_hz) : Json(nullptr)},
                      {"missing", t.report.sequence.missing},
                      {"gaps", t.report.sequence.gaps},
                      {"undecodable", t.undecodable},
                      {"publishers", publishers}});
  }
  return Json{{"path", info.path.string()},
              {"file_bytes", info.file_bytes},
              {"library", info.library},
              {"closed", info.closed},
              {"damage", info.damage.empty() ? Json(nullptr) : Json(info.damage)},
              {"messages", info.messages},
              {"chunks", info.chunks},
              {"first_ns", info.first_ns},
              {"last_ns", info.last_ns},
              {"duration_s", info.messages > 0 ? static_cast<double>(info.last_ns - info.first_ns) * 1e-9 : 0.0},
              {"metadata", info.metadata},
              {"topics", topics}};
}

void print_info(const bag::BagInfo& info) {
  const double duration = info.messages > 0 ? static_cast<double>(info.last_ns - info.first_ns) * 1e-9 : 0.0;
  std::cout << "path:      " << info.path.string() << "\n";
  std::cout << "size:      " << bytes_text(static_cast<double>(info.file_bytes));
  if (info.messages > 0)
    std::cout << " (" << std::fixed << std::setprecision(1)
              << static_cast<double>(info.file_bytes) / static_cast<double>(info.messages) << " bytes a message)";
  std::cout << ", " << info.chunks << " chunks, written by " << (info.library.empty() ? "(unnamed)" : info.library)
            << "\n";
  if (info.closed)
    std::cout << "closed:    yes\n";
  else
    std::cout << "closed:    NO, " << info.damage << "; the " << info.messages
              << " messages before it are readable and play\n";
  std::cout << "duration:  " << std::fixed << std::setprecision(3) << duration << " s";
  if (info.messages > 0) std::cout << " (" << utc_text(info.first_ns) << " to " << utc_text(info.last_ns) << ")";
  std::cout << "\nmessages:  " << info.messages << "\n";
  if (info.topics.empty()) return;
  std::size_t width = 5, type_width = 4;
  for (const auto& t : info.topics) {
    width = std::max(width, t.topic.size());
    type_width = std::max(type_width, t.type.size());
  }
  std::cout << "\n" << std::left << std::setw(static_cast<int>(width)) << "topic" << "  " << std::setw(static_cast<int>(type_width))
            << "type" << std::right << "  " << std::setw(8) << "messages" << "  " << std::setw(9) << "rate"
            << "  " << std::setw(12) << "first (s)" << "  " << std::setw(10) << "last (s)" << "  " << std::setw(6)
            << "lost" << "  gaps\n";
  for (const auto& t : info.topics) {
    std::cout << std::left << std::setw(static_cast<int>(width)) << t.topic << "  " << std::setw(static_cast<int>(type_width))
              << t.type << std::right << "  " << std::setw(8) << t.messages << "  " << std::setw(6) << std::fixed
              << std::setprecision(2);
    if (t.rate_hz)
      std::cout << *t.rate_hz << " Hz";
    else
      std::cout << "-" << "   ";
    std::cout << "  " << std::setw(12) << std::setprecision(3) << static_cast<double>(t.first_ns - info.first_ns) * 1e-9
              << "  " << std::setw(10) << static_cast<double>(t.last_ns - info.first_ns) * 1e-9 << "  " << std::setw(6)
              << t.report.sequence.missing << "  " << t.report.sequence.gaps;
    if (t.undecodable > 0) std::cout << "  (" << t.undecodable << " do not decode)";
    std::cout << "\n";
  }
  std::cout << "\nlost: Header.sequence numbers skipped per publisher on a topic and never received (messages the\n"
               "recorder did not get); first/last: seconds after the first message.\n";
}

void run_info(const std::string& file, bool json) {
  bag::BagInfo info;
  try {
    info = bag::read_bag_info(file);
  } catch (const InputError& e) {
    fail("stylecast bag info", 1, e.what());
  }
  if (json)
    std::cout << info_json(info).dump(-1, ' ', false, Json::error_handler_t::replace) << std::endl;
  else
    print_info(info);
}

// ---------------------------------------------------------------------------------------
// play

struct PlayOptions {
  std::string file;
  std::string endpoint;
  std::string endpoint_file;
  std::vector<std::string> topics;
  double rate = 1.0;
  bool loop = false;
  double start_offset_s = 0;
  double delay_s = 0.5;
  bool quiet = false;
};

void run_play(const PlayOptions& opt) {
  const std::string command = "stylecast bag play";
  const std::vector<TopicFilter> filters = parse_filters(command, opt.topics);
  install_stop_handlers();
  std::unique_ptr<bag::BagReader> reader;
  auto open = [&] {
    try {
      reader = std::make_unique<bag::BagReader>(opt.file);
    } catch (const InputError& e) {
      fail(command, 1, e.what());
    }
  };
  open();
  tr::Context context;
  std::unique_ptr<tr::Publisher> publisher;
  std::string bound;
  try {
    publisher = std::make_unique<tr::Publisher>(context, "bag-play");
    bound = publisher->bind(opt.endpoint);
  } catch (const tr::TransportError& e) {
    fail(command, kExitBadEndpoint, "cannot bind '" + opt.endpoint + "': " + e.what());
  }
  if (!opt.endpoint_file.empty()) write_file_atomically(opt.endpoint_file, bound + "\n");
  if (!opt.quiet)
    std::cerr << command << ": publishing " << opt.file << " (" << filters_text(opt.topics) << ") on " << bound << " at "
              << opt.rate << "x" << (opt.loop ? ", looping" : "") << std::endl;
  // Subscribers that connect as we bind only receive once their subscriptions have arrived.
  auto wait_until = [&](Clock::time_point t) {
    while (!stop_requested().load()) {
      const auto now = Clock::now();
      if (now >= t) return true;
      std::this_thread::sleep_for(std::min<Clock::duration>(t - now, std::chrono::milliseconds(50)));
    }
    return false;
  };
  if (!wait_until(Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt.delay_s))))
    return;
  std::uint64_t sent = 0, passes = 0;
  const auto offset_ns = static_cast<std::uint64_t>(opt.start_offset_s * 1e9);
  while (!stop_requested().load()) {
    std::optional<std::uint64_t> first_ns, base_ns;
    Clock::time_point base_wall;
    std::uint64_t sent_this_pass = 0;
    while (auto m = reader->next()) {
      if (!first_ns) first_ns = m->log_time_ns;
      if (m->log_time_ns < *first_ns + offset_ns || !matches(filters, m->topic)) continue;
      if (!base_ns) {
        base_ns = m->log_time_ns;
        base_wall = Clock::now();
      }
      const double since_s = static_cast<double>(m->log_time_ns > *base_ns ? m->log_time_ns - *base_ns : 0) * 1e-9;
      if (!wait_until(base_wall + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(since_s / opt.rate))))
        break;
      publisher->publish_raw(m->frames());
      ++sent;
      ++sent_this_pass;
    }
    ++passes;
    if (!reader->mcap().closed() && !opt.quiet && passes == 1)
      std::cerr << command << ": " << opt.file << " was not closed (" << reader->mcap().damage() << "); played the "
                << sent_this_pass << " messages before it" << std::endl;
    if (!opt.loop || stop_requested().load() || sent_this_pass == 0) break;
    open();
  }
  publisher->set_linger(std::chrono::milliseconds(1000));  // hand what is queued to the subscribers
  if (!opt.quiet) std::cerr << command << ": sent " << sent << " messages" << std::endl;
}

}  // namespace

void add_bag_commands(CLI::App& app) {
  CLI::App* bag = app.add_subcommand(
      "bag", "Record topics into MCAP files, show what a recording holds, play it back (like ros2 bag)");
  bag->require_subcommand(1);
  const std::string topics_help =
      "Topics: KIND/NAME (pose/S1), a prefix ending in '/' (pose/) or in '*' (pose/S1*). Default: all";

  auto rec = std::make_shared<RecordOptions>();
  CLI::App* record = bag->add_subcommand("record", "Record what publishers send into an MCAP file");
  record->add_option("--sub", rec->sub.endpoints, "Publisher endpoint(s), as they bind: tcp://HOST:PORT or ipc://PATH")
      ->required()
      ->type_name("ENDPOINT");
  record->add_option("--topics", rec->sub.topics, topics_help)->type_name("PREFIX");
  record->add_option("-o,--out", rec->out, "The MCAP file to write (replaced)")->required()->type_name("FILE.mcap");
  record->add_option("--duration", rec->duration_s, "Seconds to record (default: until Ctrl-C)")
      ->check(stylecast::cli::positive());
  record->add_option("--compression", rec->compression, "Chunk compression")
      ->capture_default_str()
      ->check(CLI::IsMember({"zstd", "none"}));
  record->add_option("--chunk-seconds", rec->chunk_seconds,
                     "A chunk is written at least this often: what a killed recorder can lose")
      ->capture_default_str()
      ->check(stylecast::cli::positive());
  record->add_flag("-q,--quiet", rec->quiet, "No progress lines on stderr");
  add_curve_client_options(record, rec->sub.curve_key, rec->sub.curve_server_key);
  record->footer(
      "The file is MCAP (mcap.dev): one protobuf Schema per message type (its FileDescriptorSet), one Channel per\n"
      "topic, one Message per message received (log time: receipt; publish time: Header.publish_time; sequence:\n"
      "Header.sequence), in zstd chunks with message and chunk indexes, statistics and CRCs (docs/bag.md);\n"
      "the Foxglove team's reader (npm's @mcap/core) reads it in our tests. Messages the decoder rejects are counted, not recorded. Ctrl-C closes the file;\n"
      "a recorder that is killed loses at most the last --chunk-seconds.\n"
      "Exit codes: 0 done (also after Ctrl-C), 1 bad endpoint, transport or file failure, 2 bad command line");
  record->callback([rec] { run_record(*rec); });

  auto info_file = std::make_shared<std::string>();
  auto info_json_flag = std::make_shared<bool>(false);
  CLI::App* info = bag->add_subcommand("info", "What a recording holds: topics, types, counts, rates, losses");
  info->add_option("file", *info_file, "An MCAP file")->required()->check(CLI::ExistingFile);
  info->add_flag("--json", *info_json_flag,
                 "One JSON object: {path, file_bytes, library, closed, damage, messages, chunks, first_ns, last_ns, "
                 "duration_s, metadata, topics: [{topic, type, messages, payload_bytes, first_ns, last_ns, rate_hz, "
                 "missing, gaps, undecodable, publishers: [...]}]}");
  info->footer(
      "A file that was not closed (the recorder was killed) is read up to the damage, which is named.\n"
      "Exit codes: 0 done, 1 not an MCAP file or unreadable, 2 bad command line");
  info->callback([info_file, info_json_flag] { run_info(*info_file, *info_json_flag); });

  auto play_opt = std::make_shared<PlayOptions>();
  CLI::App* play = bag->add_subcommand("play", "Publish a recording again on its recorded timing");
  play->add_option("file", play_opt->file, "An MCAP file (stylecast bag record)")->required()->check(CLI::ExistingFile);
  play->add_option("--pub", play_opt->endpoint, "Endpoint to bind; tcp://127.0.0.1:* picks a free port")
      ->required()
      ->type_name("ENDPOINT");
  play->add_option("--endpoint-file", play_opt->endpoint_file, "Write the bound endpoint to FILE (for wildcard ports)");
  play->add_option("-r,--rate", play_opt->rate, "Speed (2: twice as fast)")
      ->capture_default_str()
      ->check(stylecast::cli::positive());
  play->add_flag("--loop", play_opt->loop, "Start again after the last message");
  play->add_option("--start-offset", play_opt->start_offset_s, "Skip the first S seconds of the recording")
      ->type_name("S")
      ->check(stylecast::cli::non_negative());
  play->add_option("--topics", play_opt->topics, topics_help)->type_name("PREFIX");
  play->add_option("--delay", play_opt->delay_s,
                   "Seconds between binding and the first message, for subscribers to connect (ZeroMQ drops what "
                   "a publisher sends before a subscription arrives)")
      ->capture_default_str()
      ->check(stylecast::cli::non_negative());
  play->add_flag("-q,--quiet", play_opt->quiet, "No start and end lines on stderr");
  play->footer(
      "The payloads go out byte for byte as they were recorded, headers included (publisher_id, sequence and\n"
      "times are the original ones). Stops at the end (or Ctrl-C); a file that was not closed plays up to its\n"
      "damage.\n"
      "Exit codes: 0 done (also after Ctrl-C), 1 unreadable file or endpoint that does not bind, 2 bad command line");
  play->callback([play_opt] { run_play(*play_opt); });
}

}  // namespace stylecast::tools

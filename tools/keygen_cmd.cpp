// stylecast keygen: a CURVE key pair for the node, a publisher or a subscriber (docs/security.md).
#include <iostream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/transport/security.hpp"
#include "stylecast/transport/topic.hpp"

namespace stylecast::tools {
namespace {

namespace tr = stylecast::transport;

struct KeygenOptions {
  std::string out_dir = ".";
  std::string name;
  bool force = false;
  bool quiet = false;
};

void run_keygen(const KeygenOptions& opt) {
  if (!tr::curve_available()) {
    std::cerr << "stylecast keygen: this libzmq was built without CURVE; no keys can be made or used\n";
    throw ExitRequest{1};
  }
  const tr::CurveKeyPair keys = tr::generate_curve_key_pair();
  const tr::KeyFilePaths paths = tr::write_key_files(opt.out_dir, opt.name, keys, opt.force);
  if (opt.quiet) return;
  std::cout << "wrote " << paths.secret_file.string() << " (public and secret key, mode 0600: keep it secret)\n"
            << "wrote " << paths.public_file.string() << " (public key only: hand it out)\n"
            << "public key " << keys.public_key << "\n";
}

}  // namespace

void add_keygen_command(CLI::App& app) {
  auto opt = std::make_shared<KeygenOptions>();
  CLI::App* keygen = app.add_subcommand(
      "keygen", "Write a CURVE key pair: NAME.key (public + secret, 0600) and NAME.pub (public only)");
  keygen->add_option("--out", opt->out_dir, "Directory for the two files (created if needed)")
      ->type_name("DIR")
      ->capture_default_str();
  keygen->add_option("--name", opt->name, "Key name: the file names and the name in the allow-list log")
      ->type_name("NAME")
      ->required()
      ->check([](const std::string& name) {
        return tr::is_valid_name(name) ? std::string() : "'" + name + "': use 1-64 characters of [A-Za-z0-9_.-]";
      });
  keygen->add_flag("--force", opt->force, "Replace existing files of that name (the old key stops working)");
  keygen->add_flag("-q,--quiet", opt->quiet, "Print nothing");
  keygen->footer(
      "The node uses its NAME.key with --curve-key and lists the publishers' (and optionally the subscribers')\n"
      "NAME.pub files with --allow-publishers DIR (and --allow-subscribers DIR). Publishers and subscribers\n"
      "use their own NAME.key with --curve-key and the node's NAME.pub with --curve-server-key.\n"
      "Format: czmq's certificate text (a 'curve' section with public-key and secret-key, Z85); see\n"
      "docs/security.md.\n"
      "Exit codes: 0 written, 1 a file exists (without --force) or cannot be written, 2 bad command line.");
  keygen->callback([opt] { run_keygen(*opt); });
}

}  // namespace stylecast::tools

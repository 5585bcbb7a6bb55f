#include "internal/model_files.hpp"

#include <fstream>
#include <sstream>

#include "stylecast/common/error.hpp"
#include "weights_archive.hpp"

namespace stylecast::model {

void write_network_directory(const std::filesystem::path& dir, const std::string& metadata_name,
                             const nlohmann::json& metadata, const NamedTensors& parameters, const std::string& kind,
                             const std::function<void(const std::filesystem::path&)>& write_portable) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir.string(), "cannot create the " + kind + " directory: " + ec.message());
  const auto metadata_path = dir / metadata_name, weights_path = dir / "weights.pt";
  const auto metadata_tmp = dir / (metadata_name + ".tmp"), weights_tmp = dir / "weights.pt.tmp";
  {
    std::ofstream os(metadata_tmp);
    os << metadata.dump(2) << "\n";
    if (!os) throw InputError(metadata_path.string(), "cannot write");
  }
  try {
    torch::serialize::OutputArchive archive;
    for (const auto& [name, t] : parameters) archive.write(name, t.detach());
    archive.save_to(weights_tmp.string());
  } catch (const c10::Error& e) {
    throw InputError(weights_path.string(), std::string("cannot write: ") + e.what_without_backtrace());
  }
  const auto portable_tmp = dir / "weights.bin.tmp";
  if (write_portable) write_portable(portable_tmp);
  std::filesystem::rename(metadata_tmp, metadata_path, ec);
  if (!ec) std::filesystem::rename(weights_tmp, weights_path, ec);
  if (!ec && write_portable) std::filesystem::rename(portable_tmp, dir / "weights.bin", ec);
  if (ec) throw InputError(dir.string(), "cannot move the " + kind + " files into place: " + ec.message());
}

void read_weights(const std::filesystem::path& weights_path, const NamedTensors& parameters,
                  const std::string& metadata_name) {
  if (!std::filesystem::exists(weights_path)) throw InputError(weights_path.string(), "weights file not found");
  check_weights_archive(weights_path);
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(weights_path.string());
    torch::NoGradGuard no_grad;
    for (const auto& [name, t] : parameters) {
      torch::Tensor v;
      if (!archive.try_read(name, v)) throw InputError(weights_path.string(), "missing parameter " + name);
      if (v.sizes() != t.sizes()) {
        std::ostringstream os;
        os << "parameter " << name << " has shape " << v.sizes() << ", " << metadata_name << " implies " << t.sizes();
        throw InputError(weights_path.string(), os.str());
      }
      // t shares its storage with the network's parameter: the copy fills the network.
      torch::Tensor target = t;
      target.copy_(v);
    }
  } catch (const InputError&) {
    throw;
  } catch (const c10::Error& e) {
    throw InputError(weights_path.string(), std::string("corrupt weights: ") + e.what_without_backtrace());
  } catch (const std::exception& e) {
    // libtorch's archive reader also throws plain standard exceptions on some corrupt files
    // (std::out_of_range from a map lookup, found by fuzz_model_weights).
    throw InputError(weights_path.string(), std::string("corrupt weights: ") + e.what());
  }
}

}  // namespace stylecast::model

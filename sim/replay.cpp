#include "replay.hpp"

#include <algorithm>
#include <cctype>
#include <stdexcept>
#include <system_error>

#include "stylecast/common/error.hpp"
#include "stylecast/data/motion_file.hpp"
#include "stylecast/data/takes.hpp"
#include "stylecast/transport/topic.hpp"

namespace stylecast::sim {
namespace {

bool valid_name_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '.' || c == '-';
}

}  // namespace

std::shared_ptr<const LoadedTake> load_take_file(const std::filesystem::path& path, const ClipOptions& options) {
  auto take = std::make_shared<LoadedTake>();
  take->source = path.string();
  data::MotionReadOptions read;
  if (data::motion_format(path) == data::MotionFormat::kPoseText) {
    if (options.h36m_fps != 25 && options.h36m_fps != 50)
      throw InputError(take->source, "H3.6M files replay at 25 or 50 fps, not " + std::to_string(options.h36m_fps));
    read.h36m_even_frames = options.h36m_fps == 25;
    read.text_fps = options.h36m_fps;
    read.text_layout_hint = "a .bvh take (only H3.6M's 99-value pose text replays)";
  }
  take->clip = data::read_motion(path, read).clip;
  if (data::motion_format(path) != data::MotionFormat::kPoseText) {
    take->clip.skeleton.up_axis = options.bvh_up_axis;
    take->clip.skeleton.length_unit = options.bvh_length_unit;
  }
  take->layout = transport::PoseLayout::of(take->clip.skeleton);
  return take;
}

kinematics::PoseClip slice_clip(const kinematics::PoseClip& clip, int from, int to, const std::string& source) {
  const int frames = clip.frame_count();
  const int end = to < 0 ? frames : to;
  if (from < 0 || from >= end || end > frames)
    throw InputError(source, "frames " + std::to_string(from) + ".." + std::to_string(to) +
                                 " are not a non-empty range of its " + std::to_string(frames) +
                                 " frames (from inclusive, to exclusive)");
  kinematics::PoseClip out;
  out.skeleton = clip.skeleton;
  out.frame_time_s = clip.frame_time_s;
  out.poses = clip.poses.middleRows(from, end - from);
  return out;
}

std::string subject_name_from_path(const std::filesystem::path& path) {
  std::filesystem::path named = path;
  if (named.filename().empty()) named = named.parent_path();  // "dir/" names the directory
  std::error_code ec;
  std::string name = std::filesystem::is_directory(named, ec) ? named.filename().string() : named.stem().string();
  for (char& c : name)
    if (!valid_name_char(c)) c = '_';
  if (name.size() > transport::kMaxNameLength) name.resize(transport::kMaxNameLength);
  if (name.empty() || name == "." || name == "..") name = "subject";
  return name;
}

std::string unique_subject_name(const std::string& name, const std::vector<std::string>& taken) {
  auto is_taken = [&](const std::string& candidate) {
    return std::find(taken.begin(), taken.end(), candidate) != taken.end();
  };
  if (!is_taken(name)) return name;
  for (int k = 2;; ++k) {
    const std::string suffix = "-" + std::to_string(k);
    const std::string candidate = name.substr(0, transport::kMaxNameLength - suffix.size()) + suffix;
    if (!is_taken(candidate)) return candidate;
  }
}

std::vector<std::filesystem::path> playlist_for(const std::filesystem::path& file_or_directory) {
  std::error_code ec;
  if (std::filesystem::is_directory(file_or_directory, ec)) {
    std::vector<std::filesystem::path> takes;
    for (const data::Take& take : data::list_takes(file_or_directory)) takes.push_back(take.path);
    if (takes.empty()) throw InputError(file_or_directory.string(), "directory has no .bvh takes");
    return takes;
  }
  if (!std::filesystem::exists(file_or_directory, ec)) throw InputError(file_or_directory.string(), "no such file");
  return {file_or_directory};
}

// ---------------------------------------------------------------------------------------
// SubjectStream

SubjectStream::SubjectStream(SubjectConfig config, SteadyClock::time_point origin, double rate,
                             TakeErrorHandler on_take_error)
    : config_(std::move(config)),
      on_take_error_(std::move(on_take_error)),
      pacer_([&] {
        try {
          takes_ = playlist_for(config_.source);
          take_ = load_take_file(takes_.front(), config_.clip_options);
          const int frames = take_->clip.frame_count();
          if (config_.start_frame < 0 || config_.start_frame >= frames)
            throw InputError(take_->source, "start frame " + std::to_string(config_.start_frame) +
                                                " is not one of its " + std::to_string(frames) + " frames (0.." +
                                                std::to_string(frames - 1) + ")");
        } catch (const InputError& e) {
          if (config_.origin.empty()) throw;
          throw InputError(config_.origin, "subject '" + config_.name + "': " + e.what());
        }
        return FramePacer(origin, take_->clip.frame_time_s, rate);
      }()) {
  start_take(0, take_);
  row_ = config_.start_frame;
}

void SubjectStream::start_clock(SteadyClock::time_point origin) {
  if (next_frame_ != 0) throw std::logic_error("SubjectStream::start_clock after the stream has started");
  pacer_ = FramePacer(origin, take_->clip.frame_time_s, pacer_.rate());
}

std::shared_ptr<const LoadedTake> SubjectStream::load_or_skip(std::size_t index) {
  try {
    return load_take_file(takes_[index], config_.clip_options);
  } catch (const InputError& e) {
    ++takes_skipped_;
    if (on_take_error_) on_take_error_(std::string(e.what()) + " (take skipped)");
    return nullptr;
  }
}

void SubjectStream::start_take(std::size_t index, std::shared_ptr<const LoadedTake> take) {
  if (take_ && take->clip.frame_time_s != take_->clip.frame_time_s)
    pacer_.change_frame_time(next_frame_, take->clip.frame_time_s);
  take_ = std::move(take);
  take_index_ = index;
  row_ = 0;
  ++takes_started_;

  // Prefetch the following take now, right after this take's first frame is due, rather
  // than when this one ends: the load then eats slack of a long take instead of delaying a
  // frame. (A late frame would not shift the later ones anyway: deadlines are absolute.)
  const std::size_t count = takes_.size();
  std::size_t following = index + 1;
  if (following == count) {
    if (!config_.loop) {
      next_take_.reset();
      next_take_index_ = count;  // none
      return;
    }
    following = 0;
  }
  next_take_index_ = following;
  next_take_ = following == index ? take_ : load_or_skip(following);
}

void SubjectStream::advance() {
  if (finished_) return;
  ++next_frame_;
  if (++row_ < take_->clip.frame_count()) return;

  // The take is over: the next one that loads (at most one pass over the playlist).
  const std::size_t count = takes_.size();
  std::size_t index = take_index_;
  for (std::size_t attempt = 0; attempt < count; ++attempt) {
    index = index + 1;
    if (index == count) {
      if (!config_.loop) break;
      index = 0;
    }
    std::shared_ptr<const LoadedTake> take;
    if (index == next_take_index_) {
      take = next_take_;  // prefetched (null: it failed and was reported then)
      next_take_index_ = count;
    } else if (index == take_index_) {
      take = take_;
    } else {
      take = load_or_skip(index);
    }
    if (take) {
      start_take(index, std::move(take));
      return;
    }
  }
  finished_ = true;
}

std::uint64_t SubjectStream::skip_until(SteadyClock::time_point time) {
  std::uint64_t skipped = 0;
  while (!finished_ && next_deadline() < time) {
    advance();
    ++skipped;
  }
  return skipped;
}

}  // namespace stylecast::sim

// The Python module `matpoint` (pybind11 over the C++ core; built into build/python/):
//
//   sim = matpoint.Simulation("scenes/dam_break_2d.json", set={"/dx": 0.01}, threads=2)
//   sim.advance_to(0.5, progress=lambda s: print(s.time))
//   x = sim.particles["position"]          # N x dim NumPy view of the particles, no copy
//   matpoint.run(scene, out="out/a")        # the CLI's `matpoint run`, the same cache bit for bit
//   cache = matpoint.open_cache("out/a"); cache.frame(-1)["velocity"]
//
// Scenes are read and checked by the same loader as the CLI's; bad input raises
// matpoint.InputError with the CLI's one-line message. Stepping releases the GIL and runs in the
// simulation's own oneTBB arena (`threads`); Ctrl-C stops after the step in progress and raises
// KeyboardInterrupt, with the simulation at the end of that step.
//
// The particle views point into the simulation's arrays, which the step reorders (by grid block)
// and may reallocate. Views still referenced when the next step starts are detached first: each
// keeps the array it points to, as it was, read-only from then on, and the simulation continues
// on a copy. So a view is never dangling, and a script reads sim.particles again after stepping.
// Writes to position and velocity between steps are work done on the particles from outside:
// before the next step the simulation adds their energy change to its energy check's bound
// (Simulation::particles_changed) and takes max |v| again for dt.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <utility>
#include <variant>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <tbb/task_arena.h>

#include "app/run_command.h"
#include "matpoint/core/errors.h"
#include "matpoint/io/cache_scene.h"
#include "matpoint/io/particle_cache.h"
#include "matpoint/scene/scene_loader.h"

namespace py = pybind11;

namespace matpoint::python {

namespace {

/// Python values (dict, list, str, numbers, bool, None) as JSON, through Python's own json module
/// (NaN and infinity are refused there, as JSON has no such numbers).
nlohmann::json to_json(py::handle value) {
    const std::string text = py::module_::import("json").attr("dumps")(value, py::arg("allow_nan") = false).cast<std::string>();
    return nlohmann::json::parse(text);
}

/// `set=`: {"/json/pointer": value} (or the CLI's ["/pointer=VALUE", ...]) as --set strings.
std::vector<std::string> overrides_of(py::handle set) {
    std::vector<std::string> out;
    if (set.is_none()) return out;
    if (py::isinstance<py::dict>(set)) {
        for (auto [key, value] : set.cast<py::dict>()) out.push_back(key.cast<std::string>() + "=" + to_json(value).dump());
        return out;
    }
    for (py::handle item : set) out.push_back(item.cast<std::string>());
    return out;
}

/// What a scene argument is: a file (str or os.PathLike) or the scene itself (a dict, named
/// "<dict>" in messages and "scene" where it has no "name").
struct SceneSource {
    std::string file;
    nlohmann::json data;  ///< null for a file
};

SceneSource source_of(py::handle scene) {
    if (py::isinstance<py::dict>(scene)) {
        SceneSource s{"<dict>", to_json(scene)};
        if (s.data.is_object() && !s.data.contains("name")) s.data["name"] = "scene";
        return s;
    }
    return {py::str(py::module_::import("os").attr("fspath")(scene)).cast<std::string>(), nullptr};
}

AnyScene load(const SceneSource& source, const std::vector<std::string>& overrides) {
    if (source.data.is_null()) return load_scene(source.file, overrides);
    nlohmann::json data = source.data;
    apply_overrides(data, overrides, source.file);
    return load_scene_json(std::move(data), source.file);
}

/// The base object of a particle view: empty while the view points into the simulation, the
/// array it points to once detached (shared_ptr<void> of that std::vector).
struct ViewBase {
    std::shared_ptr<void> owned;
    py::object simulation;  ///< while attached: the simulation the view points into stays alive
};

/// A NumPy array over `data` (a std::vector of scalars, Vec or Mat): N, N x dim or N x dim x dim
/// (Eigen's column-major matrices: element [i, r, c] is F_rc of particle i).
template <class Scalar>
py::array view_of(const void* data, std::size_t n, std::vector<py::ssize_t> inner, py::object base) {
    std::vector<py::ssize_t> shape = {py::ssize_t(n)};
    std::vector<py::ssize_t> strides;
    const py::ssize_t s = sizeof(Scalar);
    if (inner.empty()) strides = {s};
    if (inner.size() == 1) shape.push_back(inner[0]), strides = {inner[0] * s, s};
    if (inner.size() == 2) shape.push_back(inner[0]), shape.push_back(inner[1]), strides = {inner[0] * inner[1] * s, s, inner[0] * s};
    return py::array(py::dtype::of<Scalar>(), shape, strides, data, base);
}

class PySimulation;

/// sim.particles: a mapping from attribute names to views (made when asked for).
struct ParticleViews {
    PySimulation* sim;
    py::object owner;  ///< keeps the simulation alive
};

class PySimulation {
public:
    PySimulation(py::handle scene, py::handle set, int threads) : m_arena(threads > 0 ? threads : tbb::task_arena::automatic) {
        const SceneSource source = source_of(scene);
        const std::vector<std::string> overrides = overrides_of(set);
        py::gil_scoped_release unlocked;
        m_arena.execute([&] { m_scene.emplace(load(source, overrides)); });
    }

    template <class F>
    decltype(auto) visit(F&& f) {
        return std::visit([&](auto& s) -> decltype(auto) { return f(*s.sim); }, *m_scene);
    }
    template <class F>
    decltype(auto) visit(F&& f) const {
        return std::visit([&](const auto& s) -> decltype(auto) { return f(std::as_const(*s.sim)); }, *m_scene);
    }
    const SceneInfo& info() const {
        return std::visit([](const auto& s) -> const SceneInfo& { return s.info; }, *m_scene);
    }

    double time() const { return visit([](const auto& s) { return double(s.time()); }); }
    long step_index() const { return visit([](const auto& s) { return s.step_index(); }); }
    int dim() const { return info().dim; }
    bool single() const {
        return std::holds_alternative<LoadedScene<2, float>>(*m_scene) || std::holds_alternative<LoadedScene<3, float>>(*m_scene);
    }
    /// The next step's dt [s] (no end time to land on).
    double dt() {
        return visit([](auto& s) {
            using T = typename std::decay_t<decltype(s)>::scalar;
            return double(s.next_dt(std::numeric_limits<T>::infinity()));
        });
    }

    /// One step of dt(); returns dt.
    double step() {
        before_step();
        double dt = 0;
        {
            const Busy busy(m_stepping);
            py::gil_scoped_release unlocked;
            m_arena.execute([&] {
                visit([&](auto& s) {
                    using T = typename std::decay_t<decltype(s)>::scalar;
                    const T h = s.next_dt(std::numeric_limits<T>::infinity());
                    s.advance_one_step(h);
                    dt = double(h);
                });
            });
        }
        return dt;
    }

    /// Steps until time == t_end (the last step cut to land there), as the CLI's run does frame by
    /// frame; after each step: Ctrl-C (KeyboardInterrupt), then progress(sim) (False stops).
    py::dict advance_to(double t_end, py::object progress, py::object self) {
        long steps = 0;
        double dt_min = std::numeric_limits<double>::infinity(), dt_max = 0;
        while (time() < t_end) {
            before_step();
            double dt = 0;
            {
                const Busy busy(m_stepping);
                py::gil_scoped_release unlocked;
                m_arena.execute([&] {
                    visit([&](auto& s) {
                        using T = typename std::decay_t<decltype(s)>::scalar;
                        const T h = s.next_dt(T(t_end));
                        if (h > T(0)) s.advance_one_step(h, s.dt_after(h, T(t_end)));
                        dt = double(h);
                    });
                });
            }
            if (!(dt > 0)) break;
            ++steps;
            dt_min = std::min(dt_min, dt), dt_max = std::max(dt_max, dt);
            if (PyErr_CheckSignals() != 0) throw py::error_already_set();
            if (!progress.is_none()) {
                const py::object go_on = progress(self);
                if (!go_on.is_none() && !go_on.cast<bool>()) break;
            }
        }
        py::dict d;
        d["steps"] = steps;
        d["dt_min"] = steps ? dt_min : 0.0;
        d["dt_max"] = dt_max;
        return d;
    }

    std::vector<std::string> particle_keys() const {
        return visit([](const auto& s) {
            const auto& p = s.particles();
            std::vector<std::string> k = {"position", "velocity", "mass", "J"};
            if (!p.F.empty()) k.push_back("F");
            if (!p.C.empty() || !p.C_float.empty()) k.push_back("C");
            if (!p.plastic.empty()) k.push_back("plastic");
            for (const char* name : {"material", "body", "id"}) k.push_back(name);
            return k;
        });
    }

    /// The view of attribute `key` (KeyError for one this simulation does not store).
    py::array particle_view(const std::string& key, py::object owner) {
        if (m_stepping) throw std::runtime_error("matpoint.Simulation: the particles change while another thread steps");
        py::object base = py::cast(ViewBase{nullptr, owner}, py::return_value_policy::move);
        ViewBase* held = &base.cast<ViewBase&>();
        py::array a = visit([&](auto& s) -> py::array {
            using Sim = std::decay_t<decltype(s)>;
            using T = typename Sim::scalar;
            constexpr py::ssize_t d = Sim::dimension;
            // The step's arrays, through the const accessor: the mutable one drops what G2P2G
            // prepared, which only a write has to (particles_changed, before the next step).
            auto& p = const_cast<ParticleSet<T, d>&>(std::as_const(s).particles());
            const std::size_t n = p.size();
            auto track = [&](auto& vec, py::array array, bool writable) {
                if (!writable) py::detail::array_proxy(array.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
                if (writable && !m_edited) {
                    m_energy_before = s.mechanical_energy();
                    m_edited = true;
                }
                if (m_views.size() >= 256)  // a script reading views in a loop between steps: forget the dead ones
                    m_views.erase(std::remove_if(m_views.begin(), m_views.end(), [](HandedOut& h) { return h.array().is_none(); }),
                                  m_views.end());
                m_views.push_back({py::weakref(array), held, &vec, [&vec]() -> std::shared_ptr<void> {
                                       using V = std::decay_t<decltype(vec)>;
                                       auto kept = std::make_shared<V>(std::move(vec));
                                       vec = *kept;  // the simulation continues on a copy
                                       return kept;
                                   }});
                return array;
            };
            if (key == "position") return track(p.x, view_of<T>(p.x.data(), n, {d}, base), true);
            if (key == "velocity") return track(p.v, view_of<T>(p.v.data(), n, {d}, base), true);
            if (key == "mass") return track(p.m, view_of<T>(p.m.data(), n, {}, base), false);
            if (key == "J") return track(p.J, view_of<T>(p.J.data(), n, {}, base), false);
            if (key == "F" && !p.F.empty()) return track(p.F, view_of<T>(p.F.data(), n, {d, d}, base), false);
            if (key == "C" && !p.C.empty()) return track(p.C, view_of<T>(p.C.data(), n, {d, d}, base), false);
            if (key == "C" && !p.C_float.empty()) return track(p.C_float, view_of<float>(p.C_float.data(), n, {d, d}, base), false);
            if (key == "plastic" && !p.plastic.empty()) return track(p.plastic, view_of<T>(p.plastic.data(), n, {}, base), false);
            if (key == "material") return track(p.material, view_of<std::int32_t>(p.material.data(), n, {}, base), false);
            if (key == "body") return track(p.body, view_of<std::int32_t>(p.body.data(), n, {}, base), false);
            if (key == "id") return track(p.id, view_of<std::int64_t>(p.id.data(), n, {}, base), false);
            throw py::key_error(key + " (this simulation stores: " + join(particle_keys()) + ")");
        });
        return a;
    }

    py::dict totals() const {
        return visit([](const auto& s) {
            const auto t = s.totals();
            py::dict d;
            d["mass"] = t.mass;
            d["momentum"] = std::vector<double>(t.momentum.data(), t.momentum.data() + t.momentum.size());
            d["kinetic_energy"] = t.kinetic_energy;
            d["angular_momentum"] =
                std::vector<double>(t.angular_momentum.data(), t.angular_momentum.data() + t.angular_momentum.size());
            return d;
        });
    }

    std::vector<std::string> material_names() const {
        return visit([](const auto& s) {
            std::vector<std::string> n;
            for (const auto& m : s.materials()) n.push_back(m.name);
            return n;
        });
    }
    std::vector<std::string> body_names() const {
        return visit([](const auto& s) {
            std::vector<std::string> n;
            for (const auto& b : s.bodies()) n.push_back(b.name);
            return n;
        });
    }
    std::string stages() const { return visit([](const auto& s) { return s.stages(); }); }
    std::size_t size() const { return visit([](const auto& s) { return s.particles().size(); }); }

    static std::string join(const std::vector<std::string>& v) {
        std::string s;
        for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
        return s;
    }

private:
    /// Views handed out since the last step: the array (weakly: the simulation does not keep its
    /// views alive), its base (alive while the array is), the attribute's array and how to take
    /// it from the simulation (leaving a copy there).
    struct HandedOut {
        py::weakref array;
        ViewBase* base;
        const void* attribute;
        std::function<std::shared_ptr<void>()> detach;
    };

    /// Detaches the views still referenced (see the file comment), then tells the simulation what
    /// writes through them changed.
    void before_step() {
        if (m_stepping) throw std::runtime_error("matpoint.Simulation: already stepping in another thread");
        // Each attribute's array is taken once and shared by all its live views (two views of
        // position point into the same memory).
        std::vector<std::pair<const void*, std::shared_ptr<void>>> taken;
        for (HandedOut& h : m_views) {
            py::object array = h.array();
            if (array.is_none()) continue;
            auto t = std::find_if(taken.begin(), taken.end(), [&](const auto& e) { return e.first == h.attribute; });
            if (t == taken.end()) t = taken.insert(taken.end(), {h.attribute, h.detach()});
            h.base->owned = t->second;
            h.base->simulation = py::none();
            py::detail::array_proxy(array.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
        }
        m_views.clear();
        if (m_edited) visit([&](auto& s) { s.particles_changed(m_energy_before); });
        m_edited = false;
    }

    /// m_stepping while a step runs with the GIL released (another Python thread may run meanwhile).
    struct Busy {
        bool& flag;
        explicit Busy(bool& f) : flag(f) { flag = true; }
        ~Busy() { flag = false; }
        Busy(const Busy&) = delete;
        Busy& operator=(const Busy&) = delete;
    };

    tbb::task_arena m_arena;
    std::optional<AnyScene> m_scene;
    bool m_stepping = false;
    std::vector<HandedOut> m_views;
    bool m_edited = false;  ///< a writable view was handed out since the last step
    double m_energy_before = 0;
};

/// matpoint.open_cache(DIR): the frames of a run's particles.h5.
class PyCache {
public:
    explicit PyCache(const std::string& dir) : m_scene(read_cache_scene(dir)) {}
    int size() const { return m_scene.frames; }
    /// Frame k (negative from the end) as a dict of NumPy arrays (rows in id order) plus "time".
    py::dict frame(int k) const {
        if (k < 0) k += m_scene.frames;
        if (k < 0 || k >= m_scene.frames)
            throw py::index_error("frame " + std::to_string(k) + " of a cache of " + std::to_string(m_scene.frames) + " frames");
        FrameData f = read_frame(m_scene.path, k);
        py::dict d;
        const py::ssize_t n = py::ssize_t(f.n), dim = f.dim;
        auto owned = [&](auto&& vec, std::vector<py::ssize_t> shape) {
            using V = std::decay_t<decltype(vec)>;
            auto* held = new V(std::move(vec));
            py::capsule free_it(held, [](void* p) { delete static_cast<V*>(p); });
            return py::array_t<typename V::value_type>(shape, held->data(), free_it);
        };
        d["time"] = f.time;
        d["position"] = owned(std::move(f.position), {n, dim});
        d["velocity"] = owned(std::move(f.velocity), {n, dim});
        d["mass"] = owned(std::move(f.mass), {n});
        d["J"] = owned(std::move(f.J), {n});
        if (!f.plastic.empty()) d["plastic"] = owned(std::move(f.plastic), {n});
        d["material"] = owned(std::move(f.material), {n});
        d["body"] = owned(std::move(f.body), {n});
        d["id"] = owned(std::move(f.id), {n});
        return d;
    }
    const CacheScene& scene() const { return m_scene; }

private:
    CacheScene m_scene;
};

/// matpoint.run: the CLI's `matpoint run` (app::run_scene).
PyCache run(py::handle scene, const std::string& out, py::handle set, int threads, bool force, bool quiet) {
    const SceneSource source = source_of(scene);
    app::RunOptions o;
    o.scene = source.file;
    o.scene_data = source.data;
    o.out = out;
    o.overrides = overrides_of(set);
    o.threads = threads;
    o.force = force;
    o.quiet = quiet;
    std::string failure;
    o.failure = &failure;
    int code = 0;
    {
        py::gil_scoped_release unlocked;
        code = app::run_scene(o);
    }
    if (code == 130) {
        PyErr_SetNone(PyExc_KeyboardInterrupt);
        throw py::error_already_set();
    }
    if (code == 3) throw SimulationError(failure + " (frames before it in " + out + " are intact)");
    if (code != 0) throw std::runtime_error("matpoint run: exit " + std::to_string(code));
    return PyCache(out);
}

}  // namespace

}  // namespace matpoint::python

using namespace matpoint;
using namespace matpoint::python;

namespace {

void bind_particles(py::module_& m) {
    py::class_<ViewBase>(m, "_ViewBase");

    py::class_<ParticleViews>(m, "Particles", "sim.particles: attribute name -> NumPy view (see Simulation.particles)")
        .def("__getitem__", [](ParticleViews& v, const std::string& key) { return v.sim->particle_view(key, v.owner); })
        .def("__contains__",
             [](const ParticleViews& v, const std::string& key) {
                 const auto k = v.sim->particle_keys();
                 return std::find(k.begin(), k.end(), key) != k.end();
             })
        .def("__len__", [](const ParticleViews& v) { return v.sim->particle_keys().size(); })
        .def("__iter__", [](const ParticleViews& v) { return py::iter(py::cast(v.sim->particle_keys())); })
        .def("keys", [](const ParticleViews& v) { return v.sim->particle_keys(); })
        .def("items",
             [](ParticleViews& v) {
                 py::list items;
                 for (const auto& k : v.sim->particle_keys()) items.append(py::make_tuple(k, v.sim->particle_view(k, v.owner)));
                 return items;
             })
        .def("__repr__", [](const ParticleViews& v) {
            return "<matpoint.Particles: " + std::to_string(v.sim->size()) + " particles, " + PySimulation::join(v.sim->particle_keys()) + ">";
        });
}

void bind_simulation(py::module_& m) {
    py::class_<PySimulation>(m, "Simulation", R"(A scene loaded and ready to step.

Simulation(scene, set=None, threads=0): scene is a path to a JSON scene or the scene as a dict;
set={"/json/pointer": value} overrides keys as the CLI's --set does; threads=0 uses every core.
Bad input raises matpoint.InputError with the CLI's message.)")
        .def(py::init<py::handle, py::handle, int>(), py::arg("scene"), py::arg("set") = py::none(), py::arg("threads") = 0)
        .def("step", &PySimulation::step, "One step of the next dt; returns dt [s].")
        .def(
            "advance_to",
            [](py::object self, double t, py::object progress) { return self.cast<PySimulation&>().advance_to(t, progress, self); },
            py::arg("t"), py::arg("progress") = py::none(),
            "Steps to time t [s]; progress(sim) after each step (returning False stops). Returns "
            "{'steps', 'dt_min', 'dt_max'}. Ctrl-C raises KeyboardInterrupt after the step in progress.")
        .def_property_readonly("time", &PySimulation::time, "simulated time [s]")
        .def_property_readonly("dt", &PySimulation::dt, "the next step's dt [s]")
        .def_property_readonly("step_index", &PySimulation::step_index)
        .def_property_readonly("dim", &PySimulation::dim)
        .def_property_readonly("precision", [](const PySimulation& s) { return s.single() ? "float" : "double"; })
        .def_property_readonly("name", [](const PySimulation& s) { return s.info().name; })
        .def_property_readonly("end_time", [](const PySimulation& s) { return s.info().end_time; }, "the scene's end_time [s]")
        .def_property_readonly("frame_rate", [](const PySimulation& s) { return s.info().frame_rate; })
        .def_property_readonly("dx", [](PySimulation& s) { return s.visit([](const auto& sim) { return double(sim.dx()); }); })
        .def_property_readonly("materials", &PySimulation::material_names, "material names (indexed by particles['material'])")
        .def_property_readonly("bodies", &PySimulation::body_names, "body names (indexed by particles['body'])")
        .def_property_readonly("stages", &PySimulation::stages, "the step's stages, as `matpoint run` prints them")
        .def_property_readonly("scene", [](const PySimulation& s) { return py::module_::import("json").attr("loads")(s.info().resolved.dump()); },
                               "the resolved scene (defaults and materials filled in), as a dict")
        .def("totals", &PySimulation::totals, "mass [kg], momentum [kg m/s], kinetic energy [J], angular momentum")
        .def("__len__", &PySimulation::size)
        .def_property_readonly(
            "particles", [](py::object self) { return ParticleViews{&self.cast<PySimulation&>(), self}; },
            R"(The particles as NumPy views without copies, in the simulation's storage order (the step
reorders them by grid block; 'id' is stable): position and velocity (N x dim, writable between
steps), mass, J, F (N x dim x dim, where stored), C, plastic (where stored), material, body, id.
Read sim.particles again after a step: a view kept across a step is detached first (a read-only
copy of the particles as they were).)");
}

void bind_cache(py::module_& m) {
    py::class_<PyCache>(m, "Cache", "matpoint.open_cache(DIR): the frames of a run's particles.h5")
        .def("__len__", &PyCache::size)
        .def("frame", &PyCache::frame, py::arg("k"), "frame k (negative from the end): dict of NumPy arrays (rows in id order) and 'time'")
        .def_property_readonly("dim", [](const PyCache& c) { return c.scene().dim; })
        .def_property_readonly("dx", [](const PyCache& c) { return c.scene().dx; })
        .def_property_readonly("frame_rate", [](const PyCache& c) { return c.scene().frame_rate; })
        .def_property_readonly("path", [](const PyCache& c) { return c.scene().path; })
        .def_property_readonly("bodies", [](const PyCache& c) { return c.scene().bodies; })
        .def_property_readonly("materials", [](const PyCache& c) {
            std::vector<std::string> n;
            for (const auto& material : c.scene().materials) n.push_back(material.name);
            return n;
        })
        .def("__repr__", [](const PyCache& c) {
            return "<matpoint.Cache " + c.scene().path + ": " + std::to_string(c.size()) + " frames>";
        });

    m.def("open_cache", [](const std::string& dir) { return PyCache(dir); }, py::arg("dir"));
    m.def("run", &run, py::arg("scene"), py::kw_only(), py::arg("out"), py::arg("set") = py::none(), py::arg("threads") = 0,
          py::arg("force") = false, py::arg("quiet") = true,
          "The CLI's `matpoint run SCENE --out OUT`: writes the same cache; returns matpoint.open_cache(out).");
}

}  // namespace

PYBIND11_MODULE(matpoint, m) {
    m.doc() = "matpoint: Material Point Method and hybrid particle/grid simulation (PIC, FLIP, APIC)";
    py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
    py::register_exception<SimulationError>(m, "SimulationError", PyExc_RuntimeError);
    py::register_exception<IoError>(m, "IoError", PyExc_OSError);

    bind_particles(m);
    bind_simulation(m);
    bind_cache(m);
}

//! The workbench's work, off the UI thread: one worker thread owns the
//! simulator, the renderer and the policy, takes `Job`s and answers with
//! `Event`s. Nothing here knows egui; the UI polls `Session::poll` each
//! frame and the worker asks for a repaint through the callback it was
//! given.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
#[cfg(not(target_arch = "wasm32"))]
use std::sync::mpsc::{Receiver, Sender, channel};
#[cfg(not(target_arch = "wasm32"))]
use std::thread::JoinHandle;

use foldsformer_lab::policies::Learned;
use foldsformer_lab::{Act, Demonstration, Diagnostics, Policy, Reading, Scene, Setup, Views, expert_states};
use foldsformer_record::Authored;
use foldsformer_sim::{ClothSpec, Frame, PickPlace, Renderer, Task};
use nalgebra::Vector3;

use crate::recording::{Recorder, RecordingSettings};

/// What the UI asks for.
#[derive(Debug, Clone)]
pub enum Job {
    /// Lay `cloth` flat; forget the actions made.
    Reset(ClothSpec),
    /// A pick-and-place by hand, in pixels of the current view (animated).
    Act {
        /// Pick pixel (column, row).
        pick_px: [f32; 2],
        /// Place pixel.
        place_px: [f32; 2],
    },
    /// Take back the last action (the cloth is laid flat and the others run again).
    Undo,
    /// Save the actions made as a general demonstration of `task`.
    SaveDemo {
        /// The task it shows.
        task: Task,
        /// A folder (gets demo.mcap) or an .mcap file.
        path: PathBuf,
    },
    /// Load a general demonstration: its frames become the sub-goal strip
    /// and the prompt of the policy.
    LoadDemo(PathBuf),
    /// Load a checkpoint (a run folder of `foldsformer train`).
    LoadPolicy(PathBuf),
    /// One action of the policy.
    PolicyStep,
    /// The policy's remaining actions of the task (cancellable).
    PolicyRun,
    /// Which views of the observation the policy reads (`eval --views`):
    /// the workbench offers `One`, `Quarter` and `Canonical`.
    SetViews(Views),
    /// Change where recordings go; a new episode starts from this state.
    SetRecording(RecordingSettings),
    /// Continue an archived episode from one of its steps: its cloth, in the
    /// archived state, with the actions before it made.
    Continue(Box<Branch>),
}

/// An archived episode's state at one step, to continue from
/// (`Job::Continue`): the new branch is archived as its own episode, with
/// its parent and step in its metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// The cloth, as the archive's configuration gives it.
    pub cloth: ClothSpec,
    /// The particles at that step (m), exactly as archived.
    pub positions: Vec<Vector3<f32>>,
    /// The solver's state at that step (`SolverState::to_bytes`), where the
    /// archive has it: with it the branch goes on exactly as the archive did.
    pub solver_state: Option<Vec<u8>>,
    /// The actions before it: pick and place pixels and the table action.
    pub actions: Vec<([f32; 2], [f32; 2], PickPlace)>,
    /// The depth views before it and at it (the sub-goal strip).
    pub strip: Vec<Vec<f32>>,
    /// The archive it comes from.
    pub parent: String,
    /// The step it continues from (actions made before it).
    pub step: usize,
}

/// The view of the cloth the UI draws.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Image width and height (px).
    pub width_px: u32,
    /// Depth (m).
    pub depth_m: Vec<f32>,
    /// Shaded colour view, 3 bytes a pixel.
    pub rgb: Vec<u8>,
    /// Cloth mask.
    pub mask: Vec<bool>,
    /// Particle positions (m).
    pub positions: Vec<Vector3<f32>>,
    /// Where the picker is during an action (m), and whether it holds the cloth.
    pub picker: Option<(Vector3<f32>, bool)>,
    /// Actions made since the reset.
    pub steps: usize,
}

/// What the policy decided at one step and how far the cloth then was
/// from the expert's.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyStep {
    /// The step (0-based).
    pub step: usize,
    /// The view it decided from.
    pub observation: View,
    /// Pick and place heatmaps (probabilities, image-sized).
    pub heatmaps: [Option<Vec<f32>>; 2],
    /// Chosen pick and place pixels.
    pub pick_px: [f32; 2],
    /// Place pixel.
    pub place_px: [f32; 2],
    /// Attention maps (the mean cross-attention per block and sub-goal).
    pub attention: Vec<foldsformer_lab::NamedMap>,
    /// Every block's attention weights, for the Attention panel.
    pub weights: Option<Arc<foldsformer_lab::AttentionWeights>>,
    /// The sub-goal frames the policy was prompted with (depth, m), in the
    /// order of the attention's sub-goal axis; empty without attention.
    pub subgoals: Vec<Vec<f32>>,
    /// Each particle's distance to the expert's after as many steps (m).
    pub errors_m: Vec<f32>,
    /// Their mean (mm).
    pub mean_error_mm: f64,
}

/// What the worker tells the UI.
#[derive(Debug, Clone)]
pub enum Event {
    /// A new view (animation frames included).
    View(View),
    /// A demonstration frame joined the strip (after a manual action), or the strip was reset.
    Strip(Vec<Vec<f32>>),
    /// The policy made a step.
    Policy(PolicyStep),
    /// The job is done.
    Done(String),
    /// The job failed: a message for the user; the state is as before it.
    Failed(String),
    /// A demonstration was loaded.
    DemoLoaded {
        /// Its task.
        task: Task,
        /// Its frames (depth, m).
        frames: Vec<Vec<f32>>,
    },
    /// A policy was loaded: its name.
    PolicyLoaded(String),
    /// Where the recordings go now.
    Recording(String),
    /// A file for the user to keep (the browser: a saved demonstration's archive).
    Download {
        /// Its name.
        name: String,
        /// Its bytes.
        bytes: Vec<u8>,
    },
}

/// The handle the UI keeps.
#[cfg(not(target_arch = "wasm32"))]
pub struct Session {
    jobs: Sender<Job>,
    events: Receiver<Event>,
    busy: Arc<AtomicBool>,
    cancel: Arc<AtomicBool>,
    worker: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session").field("busy", &self.is_busy()).finish_non_exhaustive()
    }
}

#[cfg(not(target_arch = "wasm32"))]
impl Session {
    /// Starts the worker on `cloth`, recording as `recording` says;
    /// `repaint` is called after every event.
    pub fn start(
        cloth: ClothSpec,
        recording: RecordingSettings,
        repaint: impl Fn() + Send + 'static,
    ) -> Result<Self, String> {
        let (jobs, job_rx) = channel::<Job>();
        let (event_tx, events) = channel::<Event>();
        let (ready_tx, ready) = channel::<Result<(), String>>();
        // Busy until the first view is out.
        let busy = Arc::new(AtomicBool::new(true));
        let cancel = Arc::new(AtomicBool::new(false));
        let (b, c) = (busy.clone(), cancel.clone());
        let worker = std::thread::Builder::new()
            .name("workbench".into())
            .spawn(move || {
                let send = |e: Event| {
                    let _ = event_tx.send(e);
                    repaint();
                };
                // Built on this thread: the recorders stay on it.
                let mut w = match Worker::new(&cloth, recording) {
                    Ok(w) => w,
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                let _ = ready_tx.send(Ok(()));
                w.show(&send);
                w.begin_recording(&send);
                b.store(false, Ordering::SeqCst);
                repaint();
                for job in job_rx {
                    b.store(true, Ordering::SeqCst);
                    match w.run(job, &send, &c) {
                        Ok(done) => send(Event::Done(done)),
                        Err(e) => send(Event::Failed(e)),
                    }
                    b.store(false, Ordering::SeqCst);
                    repaint();
                }
                if let Some(e) = w.recorder.end() {
                    send(Event::Failed(e));
                }
            })
            .map_err(|e| format!("cannot start the worker thread: {e}"))?;
        ready.recv().map_err(|_| "the worker thread stopped before it started".to_string())??;
        Ok(Self { jobs, events, busy, cancel, worker: Some(worker) })
    }

    /// Queues a job (a Cancel from here on is this job's).
    pub fn submit(&self, job: Job) {
        self.cancel.store(false, Ordering::SeqCst);
        self.busy.store(true, Ordering::SeqCst);
        let _ = self.jobs.send(job);
    }

    /// Whether a job is queued or running.
    pub fn is_busy(&self) -> bool {
        self.busy.load(Ordering::SeqCst)
    }

    /// Asks the running job to stop after its current action.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::SeqCst);
    }

    /// The events since the last call.
    pub fn poll(&self) -> Vec<Event> {
        self.events.try_iter().collect()
    }

    /// Waits for the next event (tests).
    pub fn wait(&self, timeout: std::time::Duration) -> Option<Event> {
        self.events.recv_timeout(timeout).ok()
    }
}

#[cfg(not(target_arch = "wasm32"))]
impl Drop for Session {
    fn drop(&mut self) {
        self.cancel();
        // Closing the channel ends the worker's loop.
        let (dead, _) = channel();
        self.jobs = dead;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

/// The browser has no threads: the worker lives on the UI's thread, and
/// `poll` runs one queued job (a Run goes a step per call, so the window
/// draws between steps and Cancel works). The window waits while an action
/// runs, and an action's animation shows as its last frame.
#[cfg(target_arch = "wasm32")]
pub struct Session {
    worker: std::cell::RefCell<Worker>,
    queue: std::cell::RefCell<std::collections::VecDeque<Job>>,
    events: std::cell::RefCell<Vec<Event>>,
    cancel: AtomicBool,
    repaint: Box<dyn Fn()>,
}

#[cfg(target_arch = "wasm32")]
impl Session {
    /// The worker on `cloth`, recording as `recording` says.
    pub fn start(
        cloth: ClothSpec,
        recording: RecordingSettings,
        repaint: impl Fn() + Send + 'static,
    ) -> Result<Self, String> {
        let session = Self {
            worker: std::cell::RefCell::new(Worker::new(&cloth, recording)?),
            queue: Default::default(),
            events: Default::default(),
            cancel: AtomicBool::new(false),
            repaint: Box::new(repaint),
        };
        let send = |e: Event| session.events.borrow_mut().push(e);
        let mut w = session.worker.borrow_mut();
        w.show(&send);
        w.begin_recording(&send);
        drop(w);
        Ok(session)
    }

    /// Queues a job.
    pub fn submit(&self, job: Job) {
        self.cancel.store(false, Ordering::SeqCst);
        self.queue.borrow_mut().push_back(job);
        (self.repaint)();
    }

    /// Whether a job is queued.
    pub fn is_busy(&self) -> bool {
        !self.queue.borrow().is_empty()
    }

    /// Stops a Run before its next step.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::SeqCst);
    }

    /// Runs the next queued job (of a Run, its next step), then returns the
    /// events since the last call.
    pub fn poll(&self) -> Vec<Event> {
        let job = self.queue.borrow_mut().pop_front();
        if let Some(job) = job {
            let send = |e: Event| self.events.borrow_mut().push(e);
            let mut w = self.worker.borrow_mut();
            let result = match job {
                Job::PolicyRun => w.policy_run_step(&send, &self.cancel).map(|next| match next {
                    RunStep::More => {
                        self.queue.borrow_mut().push_front(Job::PolicyRun);
                        None
                    }
                    RunStep::Finished(done) => Some(done),
                }),
                job => w.run(job, &send, &self.cancel).map(Some),
            };
            match result {
                Ok(Some(done)) => send(Event::Done(done)),
                Ok(None) => {}
                Err(e) => send(Event::Failed(e)),
            }
            (self.repaint)();
        }
        std::mem::take(&mut *self.events.borrow_mut())
    }
}

/// Where a Run stands after one of its steps.
enum RunStep {
    /// Steps remain.
    More,
    /// Done or cancelled: the message.
    Finished(String),
}

/// The worker's state.
struct Worker {
    setup: Setup,
    cloth: ClothSpec,
    scene: Scene,
    /// Renders the frames of a pick-and-place's motion (the scene renders its end).
    animation: (Renderer, Frame),
    actions: Vec<([f32; 2], [f32; 2], PickPlace)>,
    strip: Vec<Vec<f32>>,
    demo: Option<Demonstration>,
    policy: Option<Learned>,
    /// The reading's views, kept across checkpoints.
    views: Views,
    expert: Option<(Task, Vec<Vec<Vector3<f32>>>)>,
    recorder: Recorder,
    /// The archive and step the current episode continues, if it does.
    branch: Option<(String, usize)>,
}

/// Simulated frames between two animation frames sent (4 at 100 frames a
/// simulated second: 25 a second).
const ANIMATION_EVERY: u32 = 4;

impl Worker {
    fn new(cloth: &ClothSpec, recording: RecordingSettings) -> Result<Self, String> {
        let setup = Setup::default();
        let recorder = Recorder::new(recording, &crate::recording::session_run_id(), setup.camera)?;
        let scene = Scene::new(&setup.sim, cloth, setup.camera).map_err(|e| format!("the cloth: {e}"))?;
        let strip = vec![scene.frame().depth_m.clone()];
        let animation = (Renderer::new(setup.camera), scene.frame().clone());
        Ok(Self {
            setup,
            cloth: cloth.clone(),
            scene,
            animation,
            actions: Vec::new(),
            strip,
            demo: None,
            policy: None,
            views: Views::One,
            expert: None,
            recorder,
            branch: None,
        })
    }

    /// Starts recording a new episode from the current state.
    fn begin_recording(&mut self, send: &dyn Fn(Event)) {
        let policy = self.policy.as_ref().map_or("by hand".to_string(), |p| p.name());
        let branch = self.branch.as_ref();
        if let Some(w) = self.recorder.begin(self.scene.sim(), self.scene.frame(), &self.cloth, &policy, branch) {
            send(Event::Failed(w));
        }
        send(Event::Recording(self.recorder.describe()));
    }

    fn view(&self, picker: Option<(Vector3<f32>, bool)>) -> View {
        let frame = self.scene.frame();
        View {
            width_px: frame.width_px,
            depth_m: frame.depth_m.clone(),
            rgb: frame.rgb.clone(),
            mask: frame.mask.clone(),
            positions: self.scene.sim().cloth().positions.clone(),
            picker,
            steps: self.actions.len(),
        }
    }

    fn show(&self, send: &dyn Fn(Event)) {
        send(Event::View(self.view(None)));
        send(Event::Strip(self.strip.clone()));
    }

    /// One pick-and-place, animated and recorded; it joins the actions
    /// made and the strip.
    fn act(&mut self, act: Act, send: &dyn Fn(Event), animate: bool) -> Result<(), String> {
        let mut n = 0u32;
        let step = self.actions.len();
        let mut warning = None;
        let made = (act.pick_px, act.place_px, act.action);
        let (animation, recorder) = (&mut self.animation, &mut self.recorder);
        let record = self
            .scene
            .step(act, &self.setup.pick, |sim, picker| {
                n += 1;
                if warning.is_none() {
                    warning = recorder.motion(step, sim, &picker);
                }
                if animate && n % ANIMATION_EVERY == 0 {
                    let (renderer, frame) = (&mut animation.0, &mut animation.1);
                    renderer.render_into(sim.cloth(), frame);
                    send(Event::View(View {
                        width_px: frame.width_px,
                        depth_m: frame.depth_m.clone(),
                        rgb: frame.rgb.clone(),
                        mask: frame.mask.clone(),
                        positions: sim.cloth().positions.clone(),
                        picker: Some((picker.picker_m, picker.holding)),
                        steps: step,
                    }));
                }
            })
            .map_err(|e| e.to_string())?;
        if let Some(w) = warning.or_else(|| self.recorder.step(step, &record, self.scene.sim(), self.scene.frame())) {
            send(Event::Failed(w));
        }
        self.actions.push(made);
        self.strip.push(self.scene.frame().depth_m.clone());
        Ok(())
    }

    fn reset(&mut self, cloth: &ClothSpec) -> Result<(), String> {
        self.scene = Scene::new(&self.setup.sim, cloth, self.setup.camera).map_err(|e| format!("the cloth: {e}"))?;
        self.cloth = cloth.clone();
        self.actions.clear();
        self.strip = vec![self.scene.frame().depth_m.clone()];
        self.expert = None;
        self.branch = None;
        Ok(())
    }

    fn run(&mut self, job: Job, send: &dyn Fn(Event), cancel: &AtomicBool) -> Result<String, String> {
        match job {
            Job::Reset(cloth) => {
                self.reset(&cloth)?;
                self.show(send);
                self.begin_recording(send);
                Ok(format!("{} laid flat", cloth.shape))
            }
            Job::Act { pick_px, place_px } => {
                let act = self.scene.act_at_pixels(pick_px, place_px).map_err(|e| e.to_string())?;
                self.act(act, send, true)?;
                self.show(send);
                Ok(format!("action {} done", self.actions.len()))
            }
            Job::Undo => {
                let Some(_) = self.actions.pop() else { return Err("nothing to undo".into()) };
                let keep = std::mem::take(&mut self.actions);
                let cloth = self.cloth.clone();
                self.reset(&cloth)?;
                self.begin_recording(send);
                for (pick_px, place_px, action) in keep {
                    self.act(Act { action, pick_px, place_px, diagnostics: Diagnostics::default() }, send, false)?;
                }
                self.show(send);
                Ok(format!("back to {} actions", self.actions.len()))
            }
            Job::SaveDemo { task, path } => {
                if !task.accepts(&self.cloth.shape) {
                    return Err(format!("{task} folds {:?} cloths, not {}", task.cloth_kind(), self.cloth.shape));
                }
                let authored = Authored { task, cloth: self.cloth.clone(), actions: self.actions.clone() };
                #[cfg(not(target_arch = "wasm32"))]
                let (demo, saved) = {
                    let (demo, file) =
                        foldsformer_record::write_authored(&path, &authored, &self.setup).map_err(|e| e.to_string())?;
                    (demo, format!("saved {}", file.display()))
                };
                // The browser has no files: the archive is made in memory,
                // downloaded, and kept for Load demonstration in this page.
                #[cfg(target_arch = "wasm32")]
                let (demo, saved) = {
                    let file = foldsformer_record::demo::demo_path(&path);
                    let (demo, bytes) =
                        foldsformer_record::authored_bytes(&file, &authored, &self.setup).map_err(|e| e.to_string())?;
                    foldsformer_record::files::provide(&file, bytes.clone());
                    let name = path.file_name().map_or("demo".into(), |n| n.to_string_lossy().to_string());
                    let name = format!("{name}.mcap");
                    send(Event::Download { name: name.clone(), bytes });
                    (demo, format!("saved {} (downloaded as {name})", file.display()))
                };
                send(Event::DemoLoaded { task: demo.task, frames: demo.frames_m.clone() });
                self.demo = Some(demo);
                Ok(saved)
            }
            Job::LoadDemo(path) => {
                let demo = foldsformer_record::read_demo(&path).map_err(|e| e.to_string())?;
                send(Event::DemoLoaded { task: demo.task, frames: demo.frames_m.clone() });
                let task = demo.task;
                self.demo = Some(demo);
                self.expert = None;
                Ok(format!("loaded the {task} demonstration from {}", path.display()))
            }
            Job::LoadPolicy(path) => {
                let (model, files) = foldsformer_record::checkpoint::load_model(&path).map_err(|e| e.to_string())?;
                let name = format!("{}@{}", path.display(), files.state.weights_digest);
                let mut p = Learned::new(Arc::new(model), name.clone());
                p.capture_attention = true;
                p.set_reading(Reading { views: self.views, ..Reading::default() });
                self.policy = Some(p);
                send(Event::PolicyLoaded(name.clone()));
                Ok(format!("loaded {name}"))
            }
            Job::Continue(branch) => {
                self.reset(&branch.cloth)?;
                let exact = match &branch.solver_state {
                    Some(bytes) => {
                        let state = foldsformer_sim::SolverState::from_bytes(bytes)
                            .map_err(|e| format!("{}: {e}", branch.parent))?;
                        self.scene
                            .set_state(&branch.positions, &state)
                            .map_err(|e| format!("{}: {e}", branch.parent))?;
                        true
                    }
                    None => {
                        self.scene.set_positions(&branch.positions).map_err(|e| format!("{}: {e}", branch.parent))?;
                        false
                    }
                };
                self.actions = branch.actions.clone();
                self.strip = branch.strip.clone();
                self.branch = Some((branch.parent.clone(), branch.step));
                self.show(send);
                self.begin_recording(send);
                Ok(format!(
                    "continuing {} from step {}{}: Step the policy, or click an action",
                    branch.parent,
                    branch.step,
                    if exact {
                        ""
                    } else {
                        " (the archive has no solver state, so the cloth starts at rest: the branch may drift by \
                         millimetres from what the archived run did)"
                    }
                ))
            }
            Job::PolicyStep => self.policy_step(send).map(|s| format!("policy step {}", s + 1)),
            Job::SetViews(views) => {
                self.views = views;
                if let Some(p) = self.policy.as_mut() {
                    p.set_reading(Reading { views, ..Reading::default() });
                }
                Ok(match views {
                    Views::Quarter => "quarter turns on: a rectangle standing outside the network's window is turned a \
                                       quarter into it, chosen on the next episode's first view (attention is shown only unturned)"
                        .into(),
                    Views::Canonical => "canonical views on: the cloth is turned and zoomed into the paper's rotations \
                                         (0 to 60 deg) and sizes (50 to 59 particles), chosen on the next episode's first view \
                                         (attention is shown only unmoved)"
                        .into(),
                    other => format!("the policy reads the view as it is ({other})"),
                })
            }
            Job::SetRecording(settings) => {
                self.recorder.set(settings)?;
                self.begin_recording(send);
                Ok(self.recorder.describe())
            }
            Job::PolicyRun => loop {
                if let RunStep::Finished(done) = self.policy_run_step(send, cancel)? {
                    return Ok(done);
                }
            },
        }
    }

    /// One step of a Run: the policy's next action, unless the task's steps
    /// are done or `cancel` is set.
    fn policy_run_step(&mut self, send: &dyn Fn(Event), cancel: &AtomicBool) -> Result<RunStep, String> {
        let task = self.demo.as_ref().map(|d| d.task).ok_or("load a demonstration first")?;
        if self.actions.len() >= task.steps() {
            return Ok(RunStep::Finished(format!("{task}: {} steps done", task.steps())));
        }
        if cancel.load(Ordering::SeqCst) {
            return Ok(RunStep::Finished(format!("cancelled after {} steps", self.actions.len())));
        }
        self.policy_step(send)?;
        Ok(RunStep::More)
    }

    fn policy_step(&mut self, send: &dyn Fn(Event)) -> Result<usize, String> {
        let task = self.demo.as_ref().map(|d| d.task).ok_or("load a demonstration first (the policy's prompt)")?;
        let step = self.actions.len();
        if step >= task.steps() {
            return Err(format!("{task} has {} steps, all done: reset the cloth", task.steps()));
        }
        if !task.accepts(&self.cloth.shape) {
            return Err(format!("{task} folds {:?} cloths, not {}", task.cloth_kind(), self.cloth.shape));
        }
        if self.policy.is_none() {
            return Err("load a checkpoint first".into());
        }
        if self.expert.as_ref().is_none_or(|(t, _)| *t != task) {
            let (states, _) = expert_states(task, &self.cloth, &self.setup).map_err(|e| e.to_string())?;
            self.expert = Some((task, states));
        }
        let observation = self.view(None);
        let (Some(demo), Some(policy)) = (self.demo.as_ref(), self.policy.as_mut()) else {
            return Err("load a demonstration and a checkpoint first".into());
        };
        if step == 0 {
            policy.begin_episode(task, 0);
        }
        let decision = self.scene.decide(policy, step, demo).map_err(|e| e.to_string())?;
        let (pick_px, place_px) = (decision.pick_px, decision.place_px);
        let d = &decision.diagnostics;
        let shown = (d.pick_heatmap.clone(), d.place_heatmap.clone(), d.attention.clone(), d.weights.clone());
        let subgoals: Vec<Vec<f32>> = match (&d.weights, &self.demo) {
            (Some(w), Some(demo)) => w.frames.iter().filter_map(|&k| demo.frames_m.get(k).cloned()).collect(),
            _ => Vec::new(),
        };
        let act = self.scene.act_of(decision).map_err(|e| e.to_string())?;
        self.act(act, send, true)?;
        let expert = self.expert.as_ref().and_then(|(_, s)| s.get(step));
        let errors_m: Vec<f32> = match expert {
            Some(e) => self.scene.sim().cloth().positions.iter().zip(e).map(|(p, q)| (p - q).norm()).collect(),
            None => Vec::new(),
        };
        let mean_error_mm = errors_m.iter().map(|&e| f64::from(e)).sum::<f64>() / errors_m.len().max(1) as f64 * 1000.0;
        send(Event::Policy(PolicyStep {
            step,
            observation,
            heatmaps: [shown.0, shown.1],
            pick_px,
            place_px,
            attention: shown.2,
            weights: shown.3,
            subgoals,
            errors_m,
            mean_error_mm,
        }));
        self.show(send);
        Ok(step)
    }
}

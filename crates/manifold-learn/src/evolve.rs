//! The whole system of D §3 (Fig. 3): execute grasps with the current heuristic, keep the
//! executed ones as experiences, dream (Alg. 5), retrain the heuristic, repeat.

use crate::LearnError;
use crate::dream::{Dream, DreamParams, dream};
use crate::execute::{Trial, centre_of_mass, trials};
use crate::forest::ForestParams;
use crate::hand::LearnedHand;
use crate::heuristic::Heuristic;
use crate::memory::Memory;
use grasp_mesh::Mesh;
use hand_kin::Hand;
use hand_kin::object::ObjectModel;
use hand_kin::reach::{MeshInput, MeshPlan, prepare_mesh};
use hfts::Vector3;
use hfts::planner::PlannerParams;
use serde::{Deserialize, Serialize};

/// Parameters of an evolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvolveParams {
    /// The dreaming phase (its `samples` is `N_i`).
    pub dream: DreamParams,
    /// The heuristic's forest.
    pub forest: ForestParams,
    /// The planner (the execution module).
    pub planner: PlannerParams,
    /// How a mesh becomes the planner's input.
    pub plan: MeshPlan,
    /// Experiences gathered per training object before each dreaming (D: 20, `|M_E|` = 40 on
    /// two objects).
    pub per_object: usize,
    /// Planning attempts per object and generation at most.
    pub max_attempts: usize,
}

impl Default for EvolveParams {
    fn default() -> Self {
        EvolveParams {
            dream: DreamParams::balanced(),
            forest: ForestParams::default(),
            planner: PlannerParams::default(),
            plan: MeshPlan::default(),
            per_object: 20,
            max_attempts: 200,
        }
    }
}

/// An object prepared for planning.
pub struct Object {
    /// Its name.
    pub name: String,
    /// The planner's input (cloud, fingertip space, hierarchy, the hand's object model).
    pub input: MeshInput<ObjectModel>,
    /// Centre of mass (uniform density), input frame.
    pub com: Vector3,
}

/// An evolving grasping manifold with its heuristic.
pub struct Evolution {
    hand: LearnedHand,
    memory: Memory,
    params: EvolveParams,
}

impl Evolution {
    /// Bootstraps `M_M` (N_i uniform collision-free configurations, seed `dream.seed`) and trains
    /// the first heuristic.
    pub fn start(hand: Hand, params: EvolveParams) -> Result<Self, LearnError> {
        let collision = hand_kin::collision::CollisionModel::new(hand.kin())?;
        let memory = Memory::bootstrap(&hand, &collision, params.dream.samples, params.dream.seed)?;
        Self::resume(hand, memory, params)
    }

    /// Continues from a saved memory (the heuristic is retrained from its manifold, with the
    /// same seed, so it is the one the evolution had).
    pub fn resume(hand: Hand, memory: Memory, params: EvolveParams) -> Result<Self, LearnError> {
        let h = Heuristic::train(&hand, &memory.manifold, &params.forest)?;
        let hand = LearnedHand::new(hand, h)?;
        Ok(Evolution {
            hand,
            memory,
            params,
        })
    }

    /// The hand with the current heuristic.
    pub fn hand(&self) -> &LearnedHand {
        &self.hand
    }

    /// The memory.
    pub fn memory(&self) -> &Memory {
        &self.memory
    }

    /// The parameters.
    pub fn params(&self) -> &EvolveParams {
        &self.params
    }

    /// Changes the experiences gathered per object from the next [`Evolution::gather`] on (D
    /// Fig. 4b draws `|M_E|` at random per generation).
    pub fn set_per_object(&mut self, n: usize) {
        self.params.per_object = n.max(1);
    }

    /// Prepares a mesh (metres) for planning with this hand.
    pub fn prepare(&self, name: &str, mesh: &Mesh) -> Result<Object, LearnError> {
        let input = prepare_mesh(
            &self.hand,
            self.hand.hand().desc().radius,
            mesh,
            &self.params.plan,
        )?;
        Ok(Object {
            name: name.to_string(),
            input,
            com: centre_of_mass(mesh),
        })
    }

    /// The execution module: on every object, plans until `per_object` grasps are executed (at
    /// most `max_attempts`), and stores the first `per_object` executed configurations as
    /// experiences. Returns every trial, per object.
    pub fn gather(&mut self, objects: &[Object], seed: u64) -> Result<Vec<Vec<Trial>>, LearnError> {
        let mut all = Vec::with_capacity(objects.len());
        for (k, o) in objects.iter().enumerate() {
            let t = trials(
                &self.hand,
                self.hand.hand(),
                &o.input,
                &o.com,
                self.params.planner,
                self.params.per_object,
                self.params.max_attempts,
                seed ^ ((k as u64 + 1) << 32) ^ (self.memory.generation() as u64),
            )?;
            for tr in t.iter().filter(|t| t.accepted).take(self.params.per_object) {
                self.memory.add_experience(&tr.executed)?;
            }
            all.push(t);
        }
        Ok(all)
    }

    /// Plans `attempts` grasps on `object` with the current heuristic, without storing
    /// experiences (the evaluation of D-fig7).
    pub fn evaluate(
        &self,
        object: &Object,
        attempts: usize,
        seed: u64,
    ) -> Result<Vec<Trial>, LearnError> {
        trials(
            &self.hand,
            self.hand.hand(),
            &object.input,
            &object.com,
            self.params.planner,
            attempts,
            attempts,
            seed,
        )
    }

    /// The dreaming phase (Alg. 5) on the gathered experiences, then the heuristic retrained on
    /// the new manifold.
    pub fn dream(&mut self) -> Result<Dream, LearnError> {
        let d = dream(
            &mut self.memory,
            self.hand.hand(),
            self.hand.collision(),
            &self.params.dream,
        )?;
        let h = Heuristic::train(self.hand.hand(), &self.memory.manifold, &self.params.forest)?;
        self.hand.set_heuristic(h)?;
        Ok(d)
    }

    /// Takes the memory out (to save it).
    pub fn into_memory(self) -> Memory {
        self.memory
    }
}

function run_cartpole(seed, n_learned, outfile)
% Deisenroth's PILCO code (pilco-matlab) on the course's cart-pole, for comparison.
%
% Usage, with a checkout of https://github.com/UCL-SML/pilco-matlab (not part of this course):
%
%   octave-cli --eval "addpath(genpath('/path/to/pilco-matlab')); \
%                      addpath('tests/benchmarks/pilco_matlab'); run_cartpole(1, 6, 'cp1.txt')"
%
% The scenario is the original's settings_cp.m: a mean-of-GP policy of 10 centres through
% gSat, loss_cp of width 0.25, start N(0, 0.1^2 I), 40 steps of 0.1 s, measurement noise of
% sd 0.01, policy search by minimize with 150 line searches of at most 30 evaluations, each
% model fit starting from the last one's hyperparameters.  What this driver does itself, so
% that the system is exactly pegtutor.benchmarks.CartPoleSwingUpEnv:
%   - the plant is integrated by RK4 with 10 substeps (the original calls ode45);
%   - the trials are run here, not by the original's rollout.m;
%   - the model is fitted by fit_dynamics.m: the objective, curbs and optimiser of the
%     original's train.m, without its GPML dependencies;
%   - the dynamics model is the full GP (gp0d): up to 6 learned trials the data stay within
%     the 300 points at which the original switches to FITC.
% Success is the course's: the whole last second within 0.25 rad of upright and the cart
% within 0.2 m of the centre.
%
% Prints one line per trial and saves the log, the data, the policy, the model's
% hyperparameters and the search's progress (text format) after each one.  Its random draws are Octave's, so a seed here is not the same run as pegtutor's
% seed.  Under Octave 7.3 on the course's 2-core machine one learned iteration took 4-10 min.
rand('state', seed); randn('state', seed);
angi = 4; dyni = [1 2 3 5 6]; poli = [1 2 3 5 6]; difi = [1 2 3 4];
dt = 0.10; H = 40; mu0 = [0 0 0 0]'; S0 = diag([0.1 0.1 0.1 0.1].^2); nc = 10;
plant.noise = diag(ones(1,4)*0.01.^2); plant.dt = dt; plant.angi = angi; plant.poli = poli;
plant.dyni = dyni; plant.difi = difi; plant.prop = @propagated;
policy.fcn = @(policy,m,s)conCat(@congp,@gSat,policy,m,s); policy.maxU = 10;
[mt, St, Ct] = gTrig(mu0, S0, angi); mm = [mu0; mt]; cc = S0*Ct; ss = [S0 cc; cc' St];
Sp = ss(poli,poli); Sp = (Sp + Sp')/2;
policy.p.inputs = (bsxfun(@plus, mm(poli), chol(Sp + 1e-12*eye(5))'*randn(5, nc)))';
policy.p.targets = 0.1*randn(nc, 1);
policy.p.hyp = log([1 1 1 0.7 0.7 1 0.01])';
cost.fcn = @loss_cp; cost.gamma = 1; cost.p = 0.5; cost.width = 0.25; cost.expl = 0;
cost.angle = angi; cost.target = [0 0 0 pi]';
dynmodel.fcn = @gp0d;
opt.length = 150; opt.MFEPLS = 30; opt.verbosity = 0;
trials = struct('real_cost', [], 'predicted', [], 'solved', [], 'seconds', []);
[x, y, rc, ok] = trial(mu0 + chol(S0)'*randn(4,1), [], H, plant, cost, policy);
printf('seed %d trial 0 (random): real cost %.2f, solved %d\n', seed, rc, ok); fflush(stdout);
for j = 1:n_learned
  tic;
  dynmodel.inputs = [x(:,[1 2 3 5 6]) x(:,7)];
  dynmodel.targets = y - x(:,1:4);
  dynmodel = fit_dynamics(dynmodel, 300);
  [policy.p, fX] = minimize(policy.p, 'value', opt, mu0, S0, dynmodel, policy, plant, cost, H);
  [xx, yy, rc, ok] = trial(mu0 + chol(S0)'*randn(4,1), policy, H, plant, cost, policy);
  x = [x; xx]; y = [y; yy]; secs = toc;
  % fX(end) sums the expected costs of steps 1..H; the real cost counts the start state too
  printf('seed %d trial %d: real cost %.2f, predicted %.2f (steps 1-%d), solved %d, %.0f s\n', ...
         seed, j, rc, fX(end), H, ok, secs);
  fflush(stdout);
  trials.real_cost(end+1) = rc; trials.predicted(end+1) = fX(end);
  trials.solved(end+1) = ok; trials.seconds(end+1) = secs;
  policy_params = policy.p;  % the policy the trial ran (inputs, targets, hyp)
  model_hyp = dynmodel.hyp;  % the model it was planned on (log l, log sigma_f, log sigma_n)
  search = fX;  % the policy search's objective after each line search
  save('-text', outfile, 'trials', 'x', 'y', 'policy_params', 'model_hyp', 'search');
  if ok, break; end
end

function [x, y, rc, ok] = trial(start, pol, H, plant, cost, policy)
% one trial: observations carry noise of sd 0.01; rows of x are (obs, sin, cos, u)
state = start(:)'; obs = state + randn(1,4)*chol(plant.noise);
x = zeros(H, 7); y = zeros(H, 4); lat = zeros(H+1, 4); lat(1,:) = state;
for i = 1:H
  s = [obs'; sin(obs(4)); cos(obs(4))];
  if isempty(pol)
    u = policy.maxU*(2*rand-1);
  else
    [u, ~, ~, ~] = pol.fcn(pol, s(plant.poli), zeros(5));  % (4 outputs: the gp2d path)
  end
  x(i,:) = [obs sin(obs(4)) cos(obs(4)) u];
  state = rk4(state, u, plant.dt);
  obs = state + randn(1,4)*chol(plant.noise);
  y(i,:) = obs; lat(i+1,:) = state;
end
rc = 0;
for i = 1:H+1, rc = rc + cost.fcn(cost, lat(i,:)', zeros(4)); end
err = abs(mod(lat(end-9:end,4), 2*pi) - pi);
ok = all(err <= 0.25) && all(abs(lat(end-9:end,1)) <= 0.2);

function z = rk4(z, f, dt)
h = dt/10;
for k = 1:10
  k1 = dz(z, f); k2 = dz(z + h/2*k1, f); k3 = dz(z + h/2*k2, f); k4 = dz(z + h*k3, f);
  z = z + h/6*(k1 + 2*k2 + 2*k3 + k4);
end

function d = dz(z, f)
% the cart-pole of pegtutor.benchmarks.CartPoleSwingUpEnv.derivative (state x, v, w, theta)
l = 0.5; m = 0.5; M = 0.5; b = 0.1; g = 9.82; s = sin(z(4)); c = cos(z(4));
d = [z(2), ...
     (2*m*l*z(3)^2*s + 3*m*g*s*c + 4*f - 4*b*z(2)) / (4*(M+m) - 3*m*c^2), ...
     (-3*m*l*z(3)^2*s*c - 6*(M+m)*g*s - 6*(f - b*z(2))*c) / (4*l*(m+M) - 3*m*l*c^2), ...
     z(3)];

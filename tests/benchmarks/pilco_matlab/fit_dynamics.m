function dynmodel = fit_dynamics(dynmodel, iter)
% The full-GP fit of pilco-matlab's train.m: each output's log hyperparameters
% (log l_1..D, log sigma_f, log sigma_n) minimise curbed_nlml by minimize (iter line
% searches), starting from the last fit's values if there are any (the original keeps
% dynmodel.hyp between trials), else from the data: l = std(inputs), sigma_f = std(targets),
% sigma_n = std(targets)/10.  Curbs as train.m passes them: length scales 100, SNR 1000.
[N, D] = size(dynmodel.inputs); E = size(dynmodel.targets, 2);
curb.snr = 1000; curb.ls = 100; curb.std = std(dynmodel.inputs);
if isfield(dynmodel, 'hyp')
  start = dynmodel.hyp;
else
  start = [repmat(log(std(dynmodel.inputs))', 1, E); log(std(dynmodel.targets)); ...
           log(std(dynmodel.targets)/10)];
end
for e = 1:E
  dynmodel.hyp(:,e) = minimize(start(:,e), @curbed_nlml, struct('length', iter, 'verbosity', 0), ...
                               dynmodel.inputs, dynmodel.targets(:,e), curb);
end
